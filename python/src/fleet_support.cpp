// What python -m lidarq.fleet borrows from `lidarq scan`, so that its output is scan's: the
// frame options (parsed by the CLI's own option code, --config included) and the sequence they
// name, scan's journal (one append per record, --resume's checks), and scan's summary.

#include <malloc.h>

#include <pybind11/stl.h>

#include <fmt/format.h>

#include "bindings.hpp"
#include "frame_loader.hpp"
#include "options.hpp"
#include "scan_inputs.hpp"
#include "scan_journal.hpp"
#include "scan_record.hpp"
#include "scan_report.hpp"
#include "source_frames.hpp"
#include "verdict_record.hpp"

namespace lidarq::python {

namespace {

constexpr const char* kFooter = R"(Records: `lidarq scan`'s, appended to --output as tasks finish (in completion order:
`lidarq merge SORTED.jsonl OUT.jsonl` puts them in sequence order). --resume skips every
frame already in --output (by source and frame index) and refuses one made with other
settings. A worker that dies has its tasks run again elsewhere; a record that arrives twice
is written once. An input that cannot be scored gives an error record.

Exit status: 0 every frame scored, 1 a frame failed, 2 bad options.)";

struct FleetOptions {
  cli::ScoringOptions scoring;
  cli::SourceCli sources;
  std::vector<std::string> inputs;
  std::string files_from;
  bool recursive = false;
  int every = 1;
  std::string timestamps;
  std::string output;
  bool resume = false;
  bool force = false;
  bool cells = false;
  double threshold = 0;
  std::string scheduler;
  int workers = 0;
  int threads_per_worker = 0;
  int files_per_task = 0;  // 0: fleet.py picks (_files_per_task)
  int frames_per_task = 32;
  bool no_progress = false;
};

void add_fleet_options(CLI::App& app, FleetOptions& o) {
  cli::add_scoring_options(app, o.scoring);
  cli::add_source_options(app, o.sources);
  const char* in = "Sequence (as lidarq scan)";
  app.add_option("--files-from", o.files_from, "Also the frames listed in FILE, one per line ('-': stdin)")
      ->group(in);
  app.add_flag("--recursive", o.recursive, "Look for frames in subdirectories too")->group(in);
  app.add_option("--every", o.every, "Score one frame in N (the first, then every Nth)")
      ->capture_default_str()->group(in);
  app.add_option("--timestamps", o.timestamps, "Timestamps of the frames, one per line in sequence order")
      ->group(in);
  const char* out = "Output";
  app.add_option("--output", o.output, "JSON Lines of the records")->required()->group(out);
  app.add_flag("--resume", o.resume, "Continue the job in --output: score only frames not in it")
      ->group(out);
  app.add_flag("--force", o.force, "Empty an --output that already holds records")->group(out);
  app.add_flag("--cells", o.cells, "Include the per-cell arrays in each record")->group(out);
  app.add_option("--threshold", o.threshold,
                 "Judge each frame (anomalous below T, level 2 ERROR; overrides the calibration "
                 "of --config), list the frames below T in the summary")
      ->group(out);
  app.add_flag("--no-progress", o.no_progress, "No progress bar, even on a terminal")->group(out);
  const char* cluster = "Cluster (Dask)";
  app.add_option("--scheduler", o.scheduler,
                 "tcp://HOST:PORT of a running dask-scheduler (default: a LocalCluster here)")
      ->group(cluster);
  app.add_option("--workers", o.workers,
                 "Worker processes of the LocalCluster (default: one per core)")
      ->group(cluster);
  app.add_option("--threads-per-worker", o.threads_per_worker,
                 "Threads of each worker: on a LocalCluster, frames each worker scores at "
                 "once, one thread each (default: cores / workers); on a --scheduler's "
                 "workers, the threads of each frame's cpu scorer (default: all the cores)")
      ->group(cluster);
  app.add_option("--files-per-task", o.files_per_task,
                 "Frame files per Dask task (default: 16, fewer when that would leave a "
                 "worker thread under 4 tasks; a task costs Dask milliseconds: larger tasks spend "
                 "less on it, smaller ones balance better and lose less to a dead worker)")
      ->group(cluster);
  app.add_option("--frames-per-task", o.frames_per_task,
                 "Frames of a capture or bag per Dask task (a container is cut into ranges of "
                 "frames; a reader that cannot seek reads and drops the frames before a range, "
                 "so small ranges of a long capture cost decoding)")
      ->capture_default_str()->group(cluster);
  app.add_option("INPUT", o.inputs,
                 "Directories (their frame files and captures, sorted by name), frame files, "
                 "captures and bags");
}

Error usage(std::string message) { return fail(Errc::invalid_argument, std::move(message)); }

// How many frames a container holds, from its summary (a capture's "frames", a bag's
// messages on its topic); nullopt when it does not say or cannot be read (a worker then reads
// it whole and reports what is wrong).
std::optional<int64_t> frame_count(const std::string& path, const FrameSetup& setup,
                                   const SourceOptions& options) {
  auto source = open_frame_source(path, setup, options);
  if (!source) return std::nullopt;
  auto text = (*source)->summary_json();
  if (!text) return std::nullopt;
  const Json j = Json::parse(*text, nullptr, false);
  if (!j.is_object()) return std::nullopt;
  if (j.contains("frames") && j["frames"].is_number_integer()) return j["frames"].get<int64_t>();
  if (j.contains("topic") && j["topic"].is_string() && j.contains("topics") && j["topics"].is_array())
    for (const auto& t : j["topics"])
      if (t.value("topic", "") == j["topic"].get<std::string>() && t.contains("messages") &&
          t["messages"].is_number_integer())
        return t["messages"].get<int64_t>();
  return std::nullopt;
}

// The sequence as the workers' items (path, index, timestamp, first frame, frames; -1: all the
// rest): a frame file whole, a container in ranges of `per_task` frames, its last range open
// so that frames beyond its summary's count are read too.
py::list work_items(const std::vector<cli::ScanInput>& sequence, const FrameSetup& setup,
                    const SourceOptions& options, int per_task) {
  py::list out;
  for (const auto& s : sequence) {
    const py::object t = s.timestamp ? py::cast(*s.timestamp) : py::none();
    std::optional<int64_t> n;
    if (is_container_file(s.path)) n = frame_count(s.path, setup, options);
    int64_t first = 0;
    if (n)
      for (; first + per_task < *n; first += per_task)
        out.append(py::make_tuple(s.path, s.index, t, first, int64_t{per_task}));
    out.append(py::make_tuple(s.path, s.index, t, first, int64_t{-1}));
  }
  return out;
}

// The parsed command line as a dict for fleet.py; {"help": text} for --help.
py::dict plan(const std::vector<std::string>& argv) {
  CLI::App app{"python3 -m lidarq.fleet: lidarq scan spread over a Dask cluster", "lidarq.fleet"};
  app.footer(kFooter);
  FleetOptions o;
  add_fleet_options(app, o);
  py::dict d;
  try {
    std::vector<std::string> args(argv.rbegin(), argv.rend());  // CLI11 takes them reversed
    app.parse(args);
  } catch (const CLI::CallForHelp&) {
    d["help"] = app.help();
    return d;
  } catch (const CLI::ParseError& e) {
    std::string message = e.what();
    for (char& c : message)
      if (c == '\n') c = ' ';
    raise_error(usage(message + " (see --help)"));
  }
  cli::SetupCli& cli = o.scoring.setup;
  if (!cli.config.empty()) check(cli::apply_config_file(app, cli.config));
  if (o.every < 1) raise_error(usage(fmt::format("--every {} is not >= 1", o.every)));
  if (o.files_per_task < 0 || (o.files_per_task == 0 && cli::given(app, "--files-per-task")))
    raise_error(usage(fmt::format("--files-per-task {} is not >= 1", o.files_per_task)));
  if (o.frames_per_task < 1)
    raise_error(usage(fmt::format("--frames-per-task {} is not >= 1", o.frames_per_task)));
  if (o.workers < 0) raise_error(usage(fmt::format("--workers {} is not >= 0", o.workers)));
  if (o.resume && o.force) raise_error(usage("--resume and --force contradict"));
  const auto paths = value_or_raise(cli::expand_inputs(o.inputs, o.files_from, o.recursive));
  std::vector<double> times;
  if (!o.timestamps.empty()) times = value_or_raise(cli::read_timestamps(o.timestamps));
  const auto sequence = value_or_raise(cli::make_sequence(paths, times, o.every));
  const FrameSetup setup = value_or_raise(cli::resolve_scoring_options(o.scoring, paths));
  // What the workers rebuild the setup from: the options as set (the config file's merged in),
  // so they need neither the config file nor this command line.
  const SetupRequest request = value_or_raise(cli::setup_request(cli));
  const SetupOptions requested = value_or_raise(requested_options(request));
  // Sources and verdicts as scan has them; the workers get them as texts (call_options).
  const SourceOptions sources = value_or_raise(cli::source_options(o.sources, o.scoring));
  std::optional<double> threshold;
  if (cli::given(app, "--threshold")) threshold = o.threshold;
  const auto rule = value_or_raise(cli::resolve_verdict_rule(o.scoring, threshold, setup));
  OptionTexts source_setup;  // --sensor, --intensity-field as source_options reads them
  for (const auto& name : setup_option_names())
    if (name != "labels" && cli::given(app, "--" + name)) source_setup.emplace_back(name, cli.values.at(name));
  d["sequence"] = work_items(sequence, setup, sources, o.frames_per_task);
  d["inputs"] = sequence.size();
  d["source_setup"] = source_setup;
  d["source_args"] = source_args(app);
  d["verdict_threshold"] = threshold ? py::cast(*threshold) : py::none();
  d["calibration"] = value_or_raise(config_calibration(cli.config));
  d["options"] = option_texts(requested);
  d["elevation_table"] = requested.elevation_table ? py::cast(*requested.elevation_table) : py::none();
  d["setup_json"] = cli::setup_json(setup).dump();
  d["backend"] = to_string(o.scoring.backend.backend);
  d["device"] = o.scoring.backend.device;
  d["cells"] = o.cells;
  d["threshold"] = rule ? py::cast(rule->error_below) : py::none();  // the summary's, as scan's
  d["output"] = o.output;
  d["resume"] = o.resume;
  d["force"] = o.force;
  d["scheduler"] = o.scheduler;
  d["workers"] = o.workers;
  d["threads_per_worker"] = o.threads_per_worker;
  d["files_per_task"] = o.files_per_task;
  d["progress"] = !o.no_progress;
  return d;
}

// scan's output file: each record appended with one write, synced at most once a second;
// --resume's checks; and every record of the file, for the summary.
class Journal {
 public:
  Journal(const std::string& path, const std::string& mode, const std::string& setup_json)
      : setup_(Json::parse(setup_json)) {
    using Mode = cli::ScanJournal::Mode;
    const Mode m = mode == "resume" ? Mode::resume : mode == "overwrite" ? Mode::overwrite : Mode::create;
    journal_ = value_or_raise(cli::ScanJournal::open(path, m, &records_, cli::same_setup(path, setup_)));
  }

  // (source, frame_index, topic) of every record so far; frame_index 0 for a frame file's,
  // topic "" but for a bag's.
  std::vector<std::tuple<std::string, int64_t, std::string>> keys() const {
    std::vector<std::tuple<std::string, int64_t, std::string>> out;
    for (const auto& r : records_) {
      const Json& topic = r.contains("topic") ? r["topic"] : Json();
      out.emplace_back(r.value("source", ""), r.value("frame_index", int64_t{0}),
                       topic.is_string() ? topic.get<std::string>() : "");
    }
    return out;
  }

  // Appends one record (a line of scan_records) after checking it was made with this setup.
  void append(const std::string& line) {
    Json r = Json::parse(line);
    if (r.value("setup", Json()) != setup_)
      raise_error(fail(Errc::internal,
                       fmt::format("{}: a worker scored with other settings ({}): its lidarq "
                                   "differs from this one?",
                                   r.value("source", "?"),
                                   cli::setup_differences(r.value("setup", Json::object()), setup_))));
    check(journal_.append(r));
    records_.push_back(std::move(r));
  }

  void close() { check(journal_.close()); }

  // scan's summary of every record of the file: (the JSON as a dict, its text).
  py::tuple summary(std::optional<double> threshold) const {
    const Json s = cli::summarize(cli::by_index(records_), threshold);
    return py::make_tuple(to_python(s), cli::summary_text(s));
  }
  std::size_t size() const { return records_.size(); }

 private:
  Json setup_;
  std::vector<Json> records_;
  cli::ScanJournal journal_;
};

}  // namespace

void add_fleet_support(py::module_& m) {
  m.def("fleet_plan", &plan, py::arg("argv"),
        "The fleet job's command line, parsed as lidarq scan parses its own.");
  py::class_<Journal>(m, "Journal", "lidarq scan's crash-safe JSON Lines output.")
      .def(py::init<const std::string&, const std::string&, const std::string&>(),
           py::arg("path"), py::arg("mode"), py::arg("setup_json"))
      .def("keys", &Journal::keys)
      .def("append", &Journal::append, py::arg("line"))
      .def("close", &Journal::close)
      .def("summary", &Journal::summary, py::arg("threshold"))
      .def("__len__", &Journal::size);
  m.def("error_line",
        [](const std::string& path, int index, std::optional<double> timestamp,
           std::optional<int64_t> frame_index, const std::string& message,
           const std::string& setup_json, std::optional<double> threshold,
           const std::optional<CalibrationEntries>& calibration) {
          const Json setup = Json::parse(setup_json);
          Json error = cli::error_record(path, fail(Errc::internal, message), &setup);
          cli::add_verdict(error, value_or_raise(verdict_rule(threshold, calibration, "")), nullptr);
          Json record = cli::sequence_record({path, index, timestamp}, error);
          if (frame_index) {
            cli::InputFrame frame;
            frame.container = true;
            frame.frame_index = *frame_index;
            cli::add_source_fields(record, frame);
          }
          return cli::dump_line(record);
        },
        py::arg("path"), py::arg("index"), py::arg("timestamp"), py::arg("frame_index"),
        py::arg("message"), py::arg("setup_json"), py::arg("threshold"), py::arg("calibration"),
        "scan's error record of an input (or a container's frame) no worker could score.");
  m.def("source_option_names", &source_option_names,
        "The source options' names as the CLI spells them (\"cut-azimuth\"), keyword "
        "arguments with _.");
  m.def("expand_inputs",
        [](const std::vector<std::string>& args, const std::string& files_from, bool recursive) {
          return value_or_raise(cli::expand_inputs(args, files_from, recursive));
        },
        py::arg("args"), py::arg("files_from"), py::arg("recursive"),
        "lidarq scan's inputs: a directory's frame files sorted by name, files as they are.");
  m.def("is_container_file", &is_container_file, py::arg("path"),
        "True for inputs that hold many frames (captures, bags).");
  // Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536, so glibc hands every
  // frame's megabyte buffers back to the kernel and faults them in again for the next: KITTI
  // on 2 threads, 50 ms a frame instead of 18. The same thresholds as lidarq scan's
  // keep_frame_buffers_in_heap (scan.cpp) keep them in the heap.
  m.def("keep_frame_buffers_in_heap", [] {
    mallopt(M_MMAP_THRESHOLD, 64 << 20);
    mallopt(M_TRIM_THRESHOLD, 128 << 20);
  }, "Keeps frame-sized buffers in the heap between frames (what a fleet worker does first).");
  m.def("setup_option_names", &setup_option_names,
        "The setup options' names as the CLI spells them (\"fov-up\"), keyword arguments with _.");
}

}  // namespace lidarq::python
