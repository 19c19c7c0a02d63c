// `lidarq-monitor-replay`: feeds a recorded drive to lidarq::Monitor at the rate it was
// recorded (or faster) and prints the monitor's state changes, as the vehicle would see them.

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <chrono>
#include <iostream>
#include <thread>
#include <variant>

#include "frame_list.hpp"
#include "warning_log.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/frame_source.hpp"
#include "lidarq/io.hpp"
#include "lidarq/monitor.hpp"
#include "lidarq/quote_bytes.hpp"
#include "setup_cli.hpp"
#include "verdict_cli.hpp"

namespace {

using namespace lidarq;
using Clock = std::chrono::steady_clock;

constexpr const char* kName = "lidarq-monitor-replay";

struct Options {
  std::string dir;
  std::string ext;
  std::string timestamps;
  double rate_hz = 10.0;
  int port = 0;      // captures: --port
  std::string meta;  // captures: --meta
  std::string topic;  // bags: --topic
  cli::SetupCli setup;  // the frame options, as `lidarq scan` takes them
  std::string backend = "auto";
  std::string fallback = "cpu";
  double speed = 1.0;
  bool fast = false;
  bool verbose = false;
  HealthThresholds thresholds;
  std::optional<double> threshold;  // --threshold: the verdicts' ERROR threshold
};

double ms(std::chrono::nanoseconds d) { return std::chrono::duration<double, std::milli>(d).count(); }

// When a frame recorded at `t` is due on the replay clock, in seconds after the first frame
// (recorded at t0): the recording's own spacing (a bag's header stamps, a capture's sensor
// time, a timestamp file), divided by --speed.
double due_s(double t, double t0, double speed) { return (t - t0) / speed; }

std::string score_text(const MonitorReport& r) {
  if (r.score) return fmt::format("{:.4f}", *r.score);
  return r.status ? to_string(*r.status) : "error";
}

// " level=N (NAME)" of the state, then the frame's verdict when there is one.
std::string level_text(const MonitorReport& r) {
  const DiagnosticLevel state = diagnostic_level(r.state);
  std::string out = fmt::format(" level={} ({})", static_cast<int>(state), to_string(state));
  if (!r.verdict) return out;
  const Verdict& v = *r.verdict;
  out += fmt::format(" frame_level={} threshold={:.4f}", static_cast<int>(v.level), v.threshold);
  if (v.anomalous) out += fmt::format(" anomalous={}", *v.anomalous);
  if (v.percentile) out += fmt::format(" percentile={:.1f}", *v.percentile);
  return out;
}

// Latency summary over the reports seen.
struct Stats {
  uint64_t n = 0;
  double latency_sum = 0, latency_max = 0, scoring_sum = 0, scoring_max = 0;
  void add(const MonitorReport& r) {
    ++n;
    latency_sum += ms(r.latency);
    latency_max = std::max(latency_max, ms(r.latency));
    scoring_sum += ms(r.scoring);
    scoring_max = std::max(scoring_max, ms(r.scoring));
  }
};

class Printer {
 public:
  // `paced`: the replay follows the recording's clock at `speed`, and --verbose says when each
  // frame was due.
  Printer(const std::vector<replay::TimedFrame>& frames, bool verbose, bool paced, double speed)
      : frames_(frames), verbose_(verbose), paced_(paced), speed_(speed) {}
  void submitted(std::size_t frame_index) { index_of_sequence_.push_back(frame_index); }
  void print(const MonitorReport& r) {
    stats_.add(r);
    const auto& f = frames_[index_of_sequence_[r.sequence]];
    if (!r.warning.empty()) std::cerr << kName << ": frame " << quote_bytes(f.name) << ": " << r.warning << '\n';
    warnings_.note(f.name, r.warnings);
    if (verbose_)
      std::cout << fmt::format(
          "frame {} t={:.3f}{} score={} state={} backend={} latency_ms={:.2f} scoring_ms={:.2f} "
          "projection_ms={:.2f}{}\n",
          quote_bytes(f.name), r.timestamp,
          paced_ ? fmt::format(" due_s={:.3f}", due_s(f.timestamp, frames_.front().timestamp, speed_))
                 : "",
          score_text(r), to_string(r.state), r.backend ? to_string(*r.backend) : "none",
          ms(r.latency), ms(r.scoring), ms(r.projection), level_text(r));
    if (r.state_changed)
      std::cout << fmt::format("state {} -> {} at frame {} t={:.3f} score={}{}{}\n",
                               to_string(r.previous), to_string(r.state), quote_bytes(f.name),
                               r.timestamp, score_text(r), level_text(r),
                               r.trouble.empty() ? "" : " (" + r.trouble + ")");
    std::cout.flush();
  }
  const Stats& stats() const { return stats_; }

 private:
  const std::vector<replay::TimedFrame>& frames_;
  bool verbose_;
  bool paced_;
  double speed_;
  std::vector<std::size_t> index_of_sequence_;
  Stats stats_;
  cli::WarningLog warnings_{kName};  // one stderr line per kind per run
};

// The monitor's options: the frame setup of the command line (and --config, whose other keys
// are this tool's options), then the thresholds and backends.
Result<MonitorOptions> monitor_options(CLI::App& app, const Options& o) {
  if (!o.setup.config.empty()) LIDARQ_TRY(cli::apply_config_file(app, o.setup.config));
  LIDARQ_TRY(validate(o.thresholds));
  auto request = cli::setup_request(o.setup);
  if (!request) return request.error();
  auto setup = make_frame_setup(*request);
  if (!setup) return setup.error();
  if (setup->labels)
    return fail(Errc::invalid_argument, "--labels: the monitor scores frames, it reads no labels");
  LIDARQ_TRY(check_grid(*setup));
  MonitorOptions m;
  m.thresholds = o.thresholds;
  std::string warning;
  auto rule = cli::verdict_rule_of(o.setup.config, o.threshold, *setup, &warning);
  if (!rule) return rule.error();
  if (!warning.empty()) std::cerr << kName << ": warning: " << warning << '\n';
  m.verdicts = std::move(rule).value();
  // A calibration (or --threshold) sets the debounce thresholds unless they are given.
  if (m.verdicts && !cli::given(app, "--enter-below") && !cli::given(app, "--exit-above")) {
    m.thresholds = thresholds_of(*m.verdicts, o.thresholds);
    LIDARQ_TRY(validate(m.thresholds));
  }
  m.setup = std::move(setup).value();
  auto backend = parse_backend(o.backend);
  if (!backend) return backend.error().with_context("--backend");
  m.backend = *backend;
  if (o.fallback == "none") {
    m.fallback_backend.reset();
  } else {
    auto fallback = parse_backend(o.fallback);
    if (!fallback) return fallback.error().with_context("--fallback");
    m.fallback_backend = *fallback;
  }
  m.backpressure = o.fast ? Backpressure::block : Backpressure::drop_oldest;
  return m;
}

int run(CLI::App& app, Options& o) {
  if (!(o.speed > 0)) {
    std::cerr << kName << ": --speed must be > 0\n";
    return 2;
  }
  auto options = monitor_options(app, o);
  if (!options) {
    std::cerr << kName << ": " << options.error().message << '\n';
    return 2;
  }
  const FrameSetup setup = options->setup;
  // A capture or bag is read as it is replayed (its frames are named NAME#K); a directory is
  // listed up front.
  std::unique_ptr<FrameSource> source;
  Result<std::vector<replay::TimedFrame>> frames = std::vector<replay::TimedFrame>{};
  if (is_container_file(o.dir)) {
    SourceOptions so;
    so.capture.port = o.port;
    so.capture.meta = o.meta;
    so.bag.topic = o.topic;
    if (auto it = o.setup.values.find("sensor"); it != o.setup.values.end()) so.capture.sensor = it->second;
    auto opened = open_frame_source(o.dir, setup, so);
    if (!opened) {
      std::cerr << kName << ": " << opened.error().message << '\n';
      return 2;
    }
    source = std::move(opened).value();
  } else {
    frames = replay::list_frames(o.dir, o.ext, o.timestamps, o.rate_hz);
  }
  if (!frames) {
    std::cerr << kName << ": " << frames.error().message << '\n';
    return 2;
  }
  auto monitor = Monitor::create(std::move(options).value());
  if (!monitor) {
    std::cerr << kName << ": " << monitor.error().message << '\n';
    return 1;
  }
  Monitor& mon = **monitor;
  const BackendChoice choice = mon.backend_choice();
  std::cerr << fmt::format("{}: backend {} ({})\n", kName, to_string(choice.backend),
                           choice.reason);
  Printer printer(*frames, o.verbose, !o.fast, o.speed);
  auto drain = [&] {
    while (auto r = mon.poll()) printer.print(*r);
  };

  int unreadable = 0;
  const auto wall0 = Clock::now();
  std::optional<double> t0;
  // The next frame of the source, its name and time appended to `frames`.
  auto next_source_frame = [&]() -> std::optional<Result<Frame>> {
    auto next = source->next();
    if (!next) return std::nullopt;
    const std::size_t k = frames->size();
    const std::string name = fmt::format("{}#{}", std::filesystem::path(o.dir).stem().string(), k);
    if (!*next) {
      frames->push_back({o.dir, name, t0.value_or(0.0)});
      return Result<Frame>(next->error());
    }
    SourceFrame& sf = **next;
    const double t = sf.timestamp ? *sf.timestamp : static_cast<double>(k) / o.rate_hz;
    frames->push_back({o.dir, name, t});
    for (const auto& w : sf.warnings) std::cerr << kName << ": frame " << name << ": " << w.message << '\n';
    return Result<Frame>(std::move(sf.frame));
  };
  for (std::size_t i = 0;; ++i) {
    Result<Frame> frame = Error{};
    if (source) {
      auto got = next_source_frame();
      if (!got) break;
      frame = std::move(*got);
      if (!frame && source->last_error() && source->last_error()->fatal) {
        ++unreadable;
        std::cerr << kName << ": " << frame.error().message << '\n';
        break;
      }
    } else {
      if (i >= frames->size()) break;
      frame = read_frame((*frames)[i].path, setup);
    }
    const auto& f = (*frames)[i];
    if (!t0) t0 = f.timestamp;
    if (!frame) {
      ++unreadable;
      // A container's errors name the file already (and its topic and message).
      const std::string& message = frame.error().message;
      if (message.find(quote_bytes(f.path)) == std::string::npos)
        std::cerr << kName << ": " << quote_bytes(f.path) << ": " << message << '\n';
      else
        std::cerr << kName << ": " << message << '\n';
      continue;
    }
    if (!o.fast) {
      // Sleep until the frame's time on the replay clock, printing reports as they come.
      const auto due = wall0 + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(due_s(f.timestamp, *t0, o.speed)));
      while (Clock::now() < due)
        if (auto r = mon.wait_for(due - Clock::now())) printer.print(*r);
    }
    Status ok = std::visit(
        [&](auto&& v) { return mon.submit(std::move(v), f.timestamp); }, std::move(frame).value());
    // Only an accepted frame takes a sequence number; reports are printed on this thread, after
    // this, so the frame is known by the time its report comes.
    if (ok) printer.submitted(i);
    if (!ok) {
      ++unreadable;
      std::cerr << kName << ": " << quote_bytes(f.path) << ": " << ok.error().message << '\n';
    }
    drain();
  }
  mon.close();
  drain();

  const MonitorCounters c = mon.counters();
  const Stats& s = printer.stats();
  std::cout << fmt::format(
      "frames: {} submitted, {} scored, {} dropped, {} failed, {} unreadable; fallbacks: {}; "
      "final state: {} (backend {})\n",
      c.submitted, c.scored, c.dropped, c.failed, unreadable, c.fallbacks, to_string(mon.state()),
      to_string(mon.backend()));
  if (s.n > 0)
    std::cout << fmt::format("latency_ms: mean {:.2f} max {:.2f}; scoring_ms: mean {:.2f} max {:.2f}\n",
                             s.latency_sum / s.n, s.latency_max, s.scoring_sum / s.n, s.scoring_max);
  return unreadable > 0 || c.failed > 0 ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"Replay a recorded drive through the online health monitor and print its state "
               "changes (nominal / degraded / no_returns / fault)"};
  app.footer(
      "DIR holds frame files (.bin .csv .npy .pcd .ply, or --ext; replayed in name order), or is a "
      "RADIATE sequence (DIR/velo_lidar/*.csv with DIR/velo_lidar.txt timestamps).\n"
      "Prints 'state A -> B at frame NAME t=T score=S level=L (NAME)' per change (L: the new "
      "state's ROS DiagnosticStatus level: nominal 0 OK, degraded and fault 2 ERROR, "
      "no_returns 3 STALE; with a threshold or a calibration in --config also the frame's "
      "frame_level, threshold, anomalous, percentile), a line per frame with --verbose, and a "
      "summary.\nExit status: 0 every frame scored, 1 a frame unreadable or "
      "unscorable or no scorer, 2 bad options or input directory.\n"
      "Frame options as `lidarq scan` takes them, --config included (the output of `lidarq "
      "calibrate --out` replays): command line > --config FILE > --sensor preset > the "
      "default, the hdl64 preset with rows from elevation. A RADIATE drive: --sensor hdl32.");
  app.add_option("DIR", o.dir,
                 "The recorded frames: a directory, a capture (.pcap, .pcapng) or a ROS bag "
                 "(.bag, .mcap, .db3, a rosbag2 folder; replayed by its header stamps)")
      ->required();
  app.add_option("--port", o.port, "Captures: the sensor's UDP port (default: the vendor's)");
  app.add_option("--meta", o.meta, "Captures: the Ouster metadata JSON (default: NAME.json beside it)");
  app.add_option("--topic", o.topic,
                 "Bags: the PointCloud2 topic (default: the only one; with several, the error "
                 "lists them)");
  app.add_option("--ext", o.ext,
                 "Replay only files with this extension (default: .bin .csv .npy .pcd .ply)");
  app.add_option("--timestamps", o.timestamps,
                 "Timestamp file, lines 'Frame: NAME Time: SECONDS' (default: RADIATE's "
                 "velo_lidar.txt when present)");
  app.add_option("--rate", o.rate_hz, "Frame rate (Hz) when there is no timestamp file")
      ->check(CLI::PositiveNumber);
  cli::add_setup_options(app, o.setup);
  app.add_option("--backend", o.backend,
                 fmt::format("Scoring backend: {} (auto: a hardware Vulkan GPU when there is "
                             "one, else cpu)", fmt::join(backend_names(), ", ")))
      ->capture_default_str();
  app.add_option("--fallback", o.fallback, "Backend after a device failure, or 'none'")
      ->capture_default_str();
  app.add_option("--threshold", o.threshold,
                 "Judge each frame: anomalous below T (level 2 ERROR); overrides the "
                 "calibration of --config. Sets T_enter = T_exit = T unless they are given");
  app.add_option("--enter-below", o.thresholds.enter_below,
                 "T_enter (default with a calibration in --config: its ERROR threshold)")
      ->capture_default_str();
  app.add_option("--exit-above", o.thresholds.exit_above,
                 "T_exit (>= T_enter; with a calibration: its WARN threshold)")
      ->capture_default_str();
  app.add_option("--enter-frames", o.thresholds.enter_frames,
                 "D_enter: consecutive low frames to enter degraded")
      ->capture_default_str();
  app.add_option("--exit-frames", o.thresholds.exit_frames,
                 "D_exit: consecutive good frames to leave degraded")
      ->capture_default_str();
  app.add_option("--no-returns-frames", o.thresholds.no_returns_frames,
                 "Consecutive empty frames to enter no_returns")
      ->capture_default_str();
  app.add_option("--returns-frames", o.thresholds.returns_frames,
                 "Consecutive frames with returns to leave no_returns")
      ->capture_default_str();
  auto* speed = app.add_option("--speed", o.speed, "Replay X times faster than recorded")
                    ->capture_default_str();
  app.add_flag("--as-fast-as-possible", o.fast,
               "No pacing, and no frame dropped: each submit waits for room")
      ->excludes(speed);
  app.add_flag("--verbose", o.verbose, "A line per frame: score, state, backend, latencies");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return run(app, o);
}
