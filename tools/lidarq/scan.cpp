// `lidarq scan`: the offline job. Scores a sequence of frames (directories, files, a list),
// one JSON record per frame appended durably to --output as it is produced, so that a killed
// run resumes (--resume) with nothing lost and nothing scored twice. Reading and projecting
// run one thread ahead of scoring; a failing device falls back to the cpu backend.

#include <algorithm>
#include <chrono>
#include <csignal>
#include <malloc.h>
#include <iostream>
#include <memory>
#include <set>
#include <thread>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "commands.hpp"
#include "container_prefetch.hpp"
#include "frame_loader.hpp"
#include "scan_inputs.hpp"
#include "scan_journal.hpp"
#include "scan_prefetch.hpp"
#include "scan_progress.hpp"
#include "scan_resume.hpp"
#include "scan_record.hpp"
#include "scan_shard.hpp"
#include "scan_report.hpp"
#include "verdict_record.hpp"
#include "warning_log.hpp"
#include "source_frames.hpp"

namespace lidarq::cli {

namespace {

struct ScanOptions {
  ScoringOptions scoring;
  Projection projection = Projection::automatic;
  SourceCli sources;
  std::vector<std::string> inputs;
  std::string files_from;
  bool recursive = false;
  int every = 1;
  std::string shard;  // --shard I/N: empty for the whole sequence
  std::string timestamps;
  std::string output;
  bool resume = false;
  bool force = false;
  std::string csv;
  std::string summary;
  std::string timeline;
  double threshold = 0;
  // Frames read ahead. 8: two readers on 2 idle cores, 1000 KITTI frames: 2.42 s at 3, 2.25 at
  // 5, 2.12 at 8, no better at 12 or 16 (lavapipe: 7.4 s at 3, 5.8 at 8); ~1 MB a frame.
  int queue = 8;
  int readers = 0;  // 0: one per core less one
  bool cells = false;
};

constexpr const char* kFooter = R"(Records: one JSON object per line and per frame, as `lidarq score` writes them, with
"index" (the frame's position in the whole sequence, before --every) and "timestamp" (with
--timestamps) after "source". Without --output they go to stdout. With --threshold or a
calibration in --config (`lidarq calibrate --out`), each record has the verdict fields of
`lidarq score --help` and the summary counts frames per level.

Nothing lost: each record is appended to --output with one write as soon as it is scored (a
sync to disk at most once a second), so a run killed at any point keeps every finished
frame. --resume reads the output back, cuts off a partial last line, and scores only the
frames whose source has no record yet. SIGINT/SIGTERM finish the current frame, close the
output and exit 130/143 with the command to resume. --csv, --summary and --timeline are
written (via FILE.tmp and rename) when the sequence is complete, from every record.

A device that cannot be made or that fails mid-run (no_device, vulkan, device_lost,
out_of_memory) gives one warning and the rest of the run on the cpu backend; each record's
"backend" and "device" say which scored it.

Precedence of values: command line > --config FILE > --sensor preset > the default, the
hdl64 preset (its 4x64 cell included). Every record's "setup" says what made it (see `lidarq
score --help`); --resume refuses (exit 2, the file untouched, naming the settings that
differ) when the records in --output were made with other settings, or carry no "setup"
(an older lidarq).

Exit status: 0 every frame scored, 1 a frame failed (an error record, the others scored) or
no scorer could be made, 2 bad options, 3 Vulkan validation messages (LIDARQ_VALIDATION=1),
130 SIGINT, 143 SIGTERM.)";

volatile std::sig_atomic_t g_signal = 0;

extern "C" void on_signal(int signo) { g_signal = signo; }

// Catches SIGINT and SIGTERM for the scan's lifetime; restores the previous handlers.
class SignalGuard {
 public:
  SignalGuard() {
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~SignalGuard() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  SignalGuard(const SignalGuard&) = delete;
  SignalGuard& operator=(const SignalGuard&) = delete;

 private:
  struct sigaction old_int_ {}, old_term_ {};
};

// Frames come in buffers of megabytes, which glibc gives by mmap and returns by munmap each
// time: every frame then pays its page faults again (KITTI on the cpu backend, 2 busy cores:
// 38 frames/s without the reader thread, 24 with it; 33-35 with it once such buffers stay in
// the heap; a bag's frames read with --queue 0 spent 0.5 s of 1.3 s in the kernel). The
// bounded queue bounds the memory.
void keep_frame_buffers_in_heap() {
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 128 << 20);
}

// Everything fixed for the run.
struct Plan {
  FrameSetup setup;
  Json setup_json;  // every record's "setup"; --resume checks the file's against it
  std::vector<ScanInput> sequence;
  std::optional<double> threshold;          // the verdicts' (ERROR) threshold, when known
  std::optional<VerdictRule> verdicts;      // --threshold, or --config's calibration
  SourceOptions sources;
};

// One stderr line per warning kind per run (a run is one process): the input checks' and a
// capture's or bag's own (partial_rotation, truncated_capture, sensor_preset, ...).
WarningLog& run_warnings() {
  static WarningLog warnings;
  return warnings;
}

// The record body of a frame collected from the scorer (InFlightFrames).
Result<Json> score_frame(Prefetched& p, ScoredFrame& scored, const Plan& plan,
                         FallbackScorer& scorer, bool cells) {
  if (!p.frame) return p.frame.error();
  const MetricConfig& config = plan.setup.metric;
  LoadedFrame& frame = *p.frame;
  print_fallback_warning(scorer);  // once, at the switch
  if (!scored.score) return scored.score.error().with_context(p.input->path);
  const ProjectionStats& st = frame.stats;
  Json body = frame_record(p.input->path, *scored.score,
                           {st.points_in, st.points_used, st.out_of_fov, st.invalid},
                           {&config, scored.backend, scored.device, &scorer.choice(), cells,
                            &plan.setup_json, scored.device_projection});
  if (frame.cloud) add_label_counts(body, *frame.cloud);
  add_verdict(body, plan.verdicts, &*scored.score);
  add_input_findings(body, frame, *scored.score, config);
  run_warnings().note(p.input->path, frame.warnings);
  return body;
}

// The frame's record, or its error as one stderr line and an error record (with its STALE
// verdict when a rule is set): what every scanned input becomes.
Json record_or_error(Result<Json> body, const ScanInput& input, const Plan& plan,
                     FallbackScorer& scorer) {
  if (body) return std::move(*body);
  std::cerr << "lidarq: " << body.error().message << '\n';
  Json error = error_record(input.path, body.error(), &plan.setup_json, &scorer.choice());
  add_verdict(error, plan.verdicts, nullptr);
  return error;
}

// A frame scored now, on its own: the frames of a container, read one at a time.
Result<Json> score_frame_now(Prefetched& p, const Plan& plan, FallbackScorer& scorer, bool cells) {
  if (!p.frame) return p.frame.error();
  ScoredFrame scored = scorer.score_frame(p.frame->image, plan.setup.metric);
  return score_frame(p, scored, plan, scorer, cells);
}

Result<Plan> make_plan(ScanOptions& o) {
  Plan plan;
  // The file's values for the sequence options are needed before the frame options are
  // resolved (which applies it again, harmlessly: options with a value are left alone).
  if (!o.scoring.setup.config.empty())
    LIDARQ_TRY(apply_config_file(*o.scoring.setup.app, o.scoring.setup.config));
  if (o.every < 1) return fail(Errc::invalid_argument, fmt::format("--every {} is not >= 1", o.every));
  if (o.queue < 0 || o.queue > 64)
    return fail(Errc::invalid_argument, fmt::format("--queue {} is not in 0..64", o.queue));
  if (o.readers < 0 || o.readers > 64)
    return fail(Errc::invalid_argument, fmt::format("--readers {} is not in 0..64", o.readers));
  if (o.resume && o.output.empty())
    return fail(Errc::invalid_argument, "--resume needs --output: the records to continue");
  if (o.resume && o.force) return fail(Errc::invalid_argument, "--resume and --force contradict");
  auto paths = expand_inputs(o.inputs, o.files_from, o.recursive);
  if (!paths) return paths.error();
  std::vector<double> times;
  if (!o.timestamps.empty()) {
    auto t = read_timestamps(o.timestamps);
    if (!t) return t.error();
    times = std::move(t).value();
  }
  auto sequence = make_sequence(*paths, times, o.every);
  if (!sequence) return sequence.error();
  plan.sequence = std::move(sequence).value();
  if (!o.shard.empty()) {
    auto shard = parse_shard(o.shard);
    if (!shard) return shard.error();
    plan.sequence = shard_of(plan.sequence, *shard);
  }
  auto setup = resolve_scoring_options(o.scoring, *paths);
  if (!setup) return setup.error();
  plan.setup = std::move(setup).value();
  plan.setup_json = setup_json(plan.setup);
  std::optional<double> threshold;
  if (given(*o.scoring.setup.app, "--threshold")) threshold = o.threshold;
  auto verdicts = resolve_verdict_rule(o.scoring, threshold, plan.setup);
  if (!verdicts) return verdicts.error();
  plan.verdicts = std::move(verdicts).value();
  if (plan.verdicts) plan.threshold = plan.verdicts->error_below;
  auto sources = source_options(o.sources, o.scoring);
  if (!sources) return sources.error();
  plan.sources = std::move(sources).value();
  return plan;
}

// The finished run's csv, summary and timeline, from every record of the output.
Status write_reports(const ScanOptions& o, const Plan& plan, const std::vector<Json>& all) {
  const std::vector<Json> records = by_index(all);
  const Json summary = summarize(records, plan.threshold);
  std::cerr << summary_text(summary);
  if (!o.csv.empty()) LIDARQ_TRY(write_file_atomically(o.csv, records_csv(records)));
  if (!o.summary.empty()) LIDARQ_TRY(write_file_atomically(o.summary, summary.dump(2) + "\n"));
  if (!o.timeline.empty()) {
    const std::string title =
        o.output.empty() ? std::string("lidarq scan") : fmt::format("lidarq scan: {}", o.output);
    LIDARQ_TRY(plot::write_plot(o.timeline, timeline(records, plan.threshold, title)));
  }
  return {};
}

int fail_run(const Error& e) {
  std::cerr << "lidarq: " << e.message << '\n';
  return kExitFailed;
}

int run_scan(ScanOptions& o) {
  auto planned = make_plan(o);
  if (!planned) return usage_error(planned.error().message);
  const Plan& plan = *planned;

  const auto mode = o.resume  ? ScanJournal::Mode::resume
                    : o.force ? ScanJournal::Mode::overwrite
                              : ScanJournal::Mode::create;
  std::vector<Json> records;
  auto opened = ScanJournal::open(o.output, mode, &records, same_setup(o.output, plan.setup_json));
  if (!opened) return opened.error().code == Errc::invalid_argument ? usage_error(opened.error().message)
                                                                     : fail_run(opened.error());
  ScanJournal journal = std::move(opened).value();
  // Done: plain files by source, frames of a capture or bag by source, topic and frame_index.
  DoneFrames finished;
  for (const auto& r : records) finished.add(r);
  std::vector<ScanInput> todo;
  for (const auto& s : plan.sequence)
    if (is_container_file(s.path) || !finished.has_file(s.path)) todo.push_back(s);
  if (o.resume)
    std::cerr << fmt::format("lidarq: scan: resuming {}: {} frames done, {} to go\n", o.output,
                             plan.sequence.size() - todo.size(), todo.size());

  ScorerOptions so = scorer_options(o.scoring.backend);
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // With frames read and projected ahead on the other cores (and on this one while it waits),
  // a cpu scorer of a thread per core only contends with them (and wakes its workers for
  // each frame): scoring is about a third of a KITTI frame's CPU, so it gets a third of the
  // cores, one at least (1000 KITTI frames on 2 cores: 1.77-1.81 s against 1.89-1.94,
  // bench/RESULTS.md round 4).
  if (o.queue > 0) so.cpu_threads = std::max(1, cores / 3);
  int code = kExitOk;
  {
    auto made = make_cli_scorer(o.scoring.backend, so);
    if (!made) return fail_run(made.error());
    FallbackScorer& scorer = **made;
    SignalGuard signals;
    g_signal = 0;
    const auto containers = static_cast<std::size_t>(std::count_if(
        todo.begin(), todo.end(), [](const ScanInput& s) { return is_container_file(s.path); }));
    Progress progress(todo.size(), -1, containers);
    keep_frame_buffers_in_heap();
    auto on_device = use_device_projection(o.projection, scorer, plan.setup);
    if (!on_device) return usage_error(on_device.error().message);
    // The scorer's thread reads too while it waits (FramePrefetcher::next): one core less.
    const int readers = o.readers > 0 ? o.readers : std::max(1, cores - 1);
    FramePrefetcher frames(todo, plan.setup, o.queue, *on_device, readers);
    using Clock = std::chrono::steady_clock;
    Clock::duration waited{}, scoring{};  // where the time went, for the final line
    std::size_t scored = 0;
    // Frames go through start/collect, as many in flight as the scorer takes (two on Vulkan:
    // the next is uploaded and submitted while this one computes).
    InFlightFrames flight(scorer, plan.setup.metric, *on_device ? &plan.setup : nullptr);
    auto retire = [&]() -> Status {
      const auto t = Clock::now();
      auto [done, score] = flight.collect();
      auto body = score_frame(done, score, plan, scorer, o.cells);
      scoring += Clock::now() - t;
      ++scored;
      Json record =
          sequence_record(*done.input, record_or_error(std::move(body), *done.input, plan, scorer));
      LIDARQ_TRY(journal.append(record));
      records.push_back(std::move(record));
      frames.recycle(std::move(done));
      progress.frame_done();
      return {};
    };
    for (;;) {
      std::optional<Prefetched> next;
      if (g_signal == 0) {  // after a signal, only the frames in flight are finished
        const auto t0 = Clock::now();
        next = frames.next();
        waited += Clock::now() - t0;
      }
      if (!next) {
        if (flight.empty()) break;
        if (auto ok = retire(); !ok) return fail_run(ok.error());
        continue;
      }
      if (is_container_file(next->input->path)) {
        // The frames before it are recorded first; then its frames one by one, each its own
        // record, scored as they are read; --resume skips the ones in the output.
        while (!flight.empty())
          if (auto ok = retire(); !ok) return fail_run(ok.error());
        Status appended;
        const std::string& path = next->input->path;
        const int64_t first = finished.first_to_read(path, plan.sources.bag.topic);
        auto done = [&](const InputFrame& f) {
          return finished.has_frame(path, f.record_fields, f.frame_index);
        };
        // One frame scored and recorded; false to stop (a signal, or the output failing).
        auto score_one = [&](InputFrame& f) {
          Prefetched p{next->input, std::move(f.image)};
          const auto t = Clock::now();
          auto body = score_frame_now(p, plan, scorer, o.cells);
          scoring += Clock::now() - t;
          ++scored;
          Json record = sequence_record(
              *next->input, record_or_error(std::move(body), *next->input, plan, scorer));
          add_source_fields(record, f);
          run_warnings().note(path, f.warnings);
          appended = journal.append(record);
          if (!appended) return false;
          records.push_back(std::move(record));
          progress.frame_done(true);
          return g_signal == 0;
        };
        if (o.queue > 0) {
          // Read, decoded and projected on a thread of its own while the frame before scores.
          ContainerFrames frames(path, plan.setup, plan.sources, first,
                                 static_cast<std::size_t>(o.queue), done,
                                 [] { return g_signal == 0; });
          for (;;) {
            const auto t0 = Clock::now();
            auto f = frames.next();
            waited += Clock::now() - t0;
            // After a signal, the frames read ahead are left for --resume: none is begun.
            if (!f || g_signal != 0 || !score_one(*f)) break;
          }
        } else {
          for_each_frame(path, plan.setup, plan.sources, first, [&](InputFrame& f) {
            return done(f) ? g_signal == 0 : score_one(f);
          });
        }
        if (!appended) return fail_run(appended.error());
        progress.container_done();
        continue;
      }
      // Collected until the scorer takes another: after a fallback to the cpu, that is one.
      while (flight.full())
        if (auto ok = retire(); !ok) return fail_run(ok.error());
      const auto t = Clock::now();
      flight.start(std::move(*next));
      scoring += Clock::now() - t;
    }
    const double n = std::max<double>(1.0, static_cast<double>(scored));
    progress.finish(fmt::format(
        "per frame: {:.1f} ms reading ahead or waiting for the readers (--queue {}), {:.1f} ms "
        "scoring",
        std::chrono::duration<double, std::milli>(waited).count() / n, o.queue,
        std::chrono::duration<double, std::milli>(scoring).count() / n));
  }  // the scorer is gone: its teardown's validation messages are in the log
  if (auto ok = journal.close(); !ok) return fail_run(ok.error());
  if (g_signal != 0) {
    const int signo = g_signal;
    // A capture or a bag holds an unknown number of frames: then the inputs are counted.
    const std::size_t inputs = plan.sequence.size();
    const bool frames_known = std::none_of(plan.sequence.begin(), plan.sequence.end(),
                                           [](const ScanInput& s) { return is_container_file(s.path); });
    const std::string done =
        frames_known ? fmt::format("{} of {} frames", records.size(), inputs)
                     : fmt::format("{} frames of {} input{}", records.size(), inputs, inputs == 1 ? "" : "s");
    std::cerr << fmt::format("lidarq: scan: stopped by {} after {}; the records so far are in {}. "
                             "To continue: the same command with --resume\n",
                             signo == SIGINT ? "SIGINT" : "SIGTERM", done,
                             o.output.empty() ? "stdout" : o.output);
    return report_validation(so, 128 + signo);
  }
  if (auto ok = write_reports(o, plan, records); !ok) code = fail_run(ok.error());
  const bool any_error = std::any_of(records.begin(), records.end(), [](const Json& r) {
    return r.value("status", "") == "error";
  });
  if (code == kExitOk && any_error) code = kExitFailed;
  return report_validation(so, code);
}

}  // namespace

Command add_scan_command(CLI::App& parent) {
  auto o = std::make_shared<ScanOptions>();
  CLI::App* app = parent.add_subcommand(
      "scan", "Score a recorded sequence (directories, files, a list), resumably, into JSON Lines");
  app->footer(kFooter);
  add_scoring_options(*app, o->scoring);
  add_projection_option(*app, o->projection);
  add_source_options(*app, o->sources);
  const char* in = "Sequence";
  app->add_option("--files-from", o->files_from, "Also the frames listed in FILE, one per line ('-': stdin)")
      ->group(in);
  app->add_flag("--recursive", o->recursive, "Look for frames in subdirectories too")->group(in);
  app->add_option("--every", o->every, "Score one frame in N (the first, then every Nth)")
      ->capture_default_str()->group(in);
  app->add_option("--timestamps", o->timestamps,
                  "Timestamps of the frames, one per line in sequence order (the last number of "
                  "a line, so RADIATE's velo_lidar.txt works as it is)")
      ->group(in);
  app->add_option("--shard", o->shard,
                  "Only part I of N of the sequence (inputs I, I+N, ...; I from 0): N machines "
                  "scan it together, `lidarq merge` joins their outputs")
      ->type_name("I/N")->group(in);
  app->add_option("--queue", o->queue,
                  "Frames read and projected ahead of the scorer (0: no reader thread)")
      ->capture_default_str()->group(in);
  app->add_option("--readers", o->readers,
                  "Threads reading and projecting frames ahead, each a frame of its own, the "
                  "scorer's thread reading with them while it waits (at most --queue; 0: one "
                  "per core less one)")
      ->capture_default_str()->group(in);
  const char* out = "Output";
  app->add_option("--output", o->output, "JSON Lines of the records (default: stdout)")->group(out);
  app->add_flag("--resume", o->resume, "Continue the scan in --output: score only frames not in it")
      ->group(out);
  app->add_flag("--force", o->force, "Empty an --output that already holds records")->group(out);
  app->add_option("--csv", o->csv, "A CSV table of the records, written when the scan is complete")
      ->group(out);
  app->add_option("--summary", o->summary,
                  "The summary as JSON (counts per status, frames below --threshold)")
      ->group(out);
  app->add_option("--timeline", o->timeline, "The score over the sequence as a plot (.png or .svg)")
      ->group(out);
  app->add_option("--threshold", o->threshold,
                  "Judge each frame (anomalous below T, level 2 ERROR; overrides the calibration "
                  "of --config), list the frames below T in the summary, draw T on the timeline")
      ->group(out);
  app->add_flag("--cells", o->cells, "Include the per-cell arrays in each record")->group(out);
  app->add_option("INPUT", o->inputs,
                  "Directories (their frame files and captures, sorted by name), frame files and "
                  "captures (.pcap, .pcapng: one record per frame, resumed by frame_index)");
  return {app, [o] { return run_scan(*o); }};
}

}  // namespace lidarq::cli
