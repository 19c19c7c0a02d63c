// `lidarq monitor --udp [ADDR:]PORT`: a live sensor's UDP stream into frames, scored by the
// Monitor, one JSON line per scored frame and one per state change. Silence for longer than
// --stale-after is a state of its own, "stale".

#include <algorithm>
#include <chrono>
#include <csignal>
#include <iostream>
#include <map>
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "commands.hpp"
#include "frame_loader.hpp"
#include "lidarq/monitor.hpp"
#include "lidarq/packet_stream.hpp"
#include "source_frames.hpp"
#include "udp_socket.hpp"
#include "verdict_record.hpp"
#include "warning_log.hpp"

namespace lidarq::cli {

namespace {

using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_stop(int) { g_stop = 1; }

struct MonitorCliOptions {
  ScoringOptions scoring;
  SourceCli sources;
  std::string udp;
  double stale_after = 1.0;
  double duration = 0;
  bool exit_when_stale = false;
  std::optional<double> threshold;  // --threshold: the verdicts' ERROR threshold
};

constexpr const char* kFooter = R"(Listens to a sensor's UDP stream (Velodyne autodetected; Ouster with --meta), assembles
frames and scores each with the health monitor. stdout, one JSON object per line:
  {"type": "frame", "source", "frame_index", "timestamp", "status", "score", "state",
   "sensor", "completeness", "warnings"} per scored frame (as `lidarq score` of a capture),
   with --threshold or a calibration in --config also its verdict (as `lidarq score`:
   "threshold", "warn_threshold", "anomalous", "percentile", "z_score", "level");
  {"type": "state", "from", "to", "frame_index", "timestamp", "level", "level_name",
   "trouble"} per state change: "level" the new state's ROS DiagnosticStatus level (nominal
   0 OK, degraded and fault 2 ERROR, no_returns and stale 3 STALE), "trouble" where it is
   ("rain-like scatter in sectors 2-4, ground band", "" when nothing stands out), and with a
   verdict the frame's "frame_level", "threshold", "anomalous", "percentile"; "stale" when
   the sensor has been silent for --stale-after seconds (the frame in progress is scored
   first), and back when packets come again. A calibration's ERROR and WARN thresholds are
   the debounce's T_enter and T_exit. Each warning kind is also printed once on stderr.
Runs until SIGINT/SIGTERM, --duration, or with --exit-when-stale the first stale.)";

// What a submitted frame's line says besides the monitor's report.
struct Pending {
  int64_t frame_index = 0;
  std::string record_fields;
  std::vector<FrameWarning> warnings;
};

class LiveMonitor {
 public:
  LiveMonitor(Monitor& monitor, std::string source) : mon_(monitor), source_(std::move(source)) {}

  Status submit(SourceFrame f) {
    auto* image = std::get_if<RangeImage>(&f.frame);
    if (!image) return fail(Errc::internal, "a live frame is not an image");
    const uint64_t seq = submitted_++;
    pending_[seq] = {f.frame_index, std::move(f.record_fields), std::move(f.warnings)};
    last_index_ = f.frame_index;
    auto ok = mon_.submit(std::move(*image), f.timestamp.value_or(0.0));
    if (!ok) pending_.erase(seq);
    return ok;
  }

  void print(const MonitorReport& r) {
    Pending p;
    if (auto it = pending_.find(r.sequence); it != pending_.end()) {
      p = std::move(it->second);
      pending_.erase(it);
    }
    Json line;
    line["type"] = "frame";
    line["source"] = source_;
    line["frame_index"] = p.frame_index;
    line["timestamp"] = r.timestamp;
    line["status"] = r.status ? to_string(*r.status) : "error";
    line["score"] = r.score ? number_or_null(*r.score) : Json(nullptr);
    line["state"] = to_string(r.state);
    // The monitor's input checks, then the source's (completeness), each finding once.
    std::vector<FrameWarning> warnings = r.warnings;
    for (auto& w : p.warnings)
      if (std::none_of(warnings.begin(), warnings.end(), [&](const FrameWarning& x) {
            return x.kind == w.kind && x.message == w.message;
          }))
        warnings.push_back(std::move(w));
    add_fields_and_warnings(line, p.record_fields, warnings);
    log_.note(source_, warnings);
    if (r.verdict) add_verdict(line, *r.verdict);
    if (r.error) line["error"] = r.error->message;
    std::cout << line.dump(-1, ' ', false, Json::error_handler_t::replace) << '\n';
    if (r.state_changed) {
      Json change = state_json(to_string(r.previous), to_string(r.state), diagnostic_level(r.state),
                               p.frame_index, r.timestamp);
      change["trouble"] = r.trouble;
      if (r.verdict) {
        Json v;
        add_verdict(v, *r.verdict);
        for (auto& [k, value] : v.items()) change[k == "level" ? "frame_level" : k] = value;
      }
      std::cout << change.dump(-1, ' ', false, Json::error_handler_t::replace) << '\n';
    }
    state_ = to_string(r.state);
    level_of_state_ = diagnostic_level(r.state);
    last_time_ = r.timestamp;
    std::cout.flush();
  }

  // A state line of the stale state machine (going stale, or back to `to`'s state).
  void state_line(const std::string& from, const std::string& to, int64_t index, double t) {
    const DiagnosticLevel level = to == "stale" ? DiagnosticLevel::stale : level_of_state_;
    std::cout << state_json(from, to, level, index, t).dump() << '\n';
    std::cout.flush();
  }

  // Prints every report that is ready, waiting up to `wait` for the pending ones.
  void drain(std::chrono::milliseconds wait = std::chrono::milliseconds(0)) {
    const auto until = Clock::now() + wait;
    while (true) {
      while (auto r = mon_.poll()) print(*r);
      if (pending_.empty() || Clock::now() >= until) return;
      if (auto r = mon_.wait_for(until - Clock::now())) print(*r);
    }
  }

  const std::string& state() const { return state_; }
  int64_t last_index() const { return last_index_; }
  double last_time() const { return last_time_; }

 private:
  static Json state_json(const std::string& from, const std::string& to, DiagnosticLevel level,
                         int64_t index, double t) {
    return Json{{"type", "state"}, {"from", from},      {"to", to},
                {"frame_index", index}, {"timestamp", t}, {"level", static_cast<int>(level)},
                {"level_name", to_string(level)}};
  }

  Monitor& mon_;
  std::string source_;
  uint64_t submitted_ = 0;
  std::map<uint64_t, Pending> pending_;  // bounded by the monitor's own queue
  std::string state_ = "unknown";
  DiagnosticLevel level_of_state_ = diagnostic_level(HealthState::unknown);
  WarningLog log_;  // one stderr line per warning kind per run
  int64_t last_index_ = -1;
  double last_time_ = 0;
};

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

int run_monitor(MonitorCliOptions& o) {
  auto setup = resolve_scoring_options(o.scoring, {});
  if (!setup) return usage_error(setup.error().message);
  auto sources = source_options(o.sources, o.scoring);
  if (!sources) return usage_error(sources.error().message);
  auto at = parse_endpoint(o.udp);
  if (!at) return usage_error("--udp: " + at.error().message);
  if (!(o.stale_after > 0)) return usage_error("--stale-after must be > 0");
  auto stream = PacketStream::open(sources->capture, *setup);
  if (!stream) return usage_error(stream.error().message);
  auto verdicts = resolve_verdict_rule(o.scoring, o.threshold, *setup);
  if (!verdicts) return usage_error(verdicts.error().message);
  auto socket = UdpSocket::bind(*at);
  if (!socket) return failed(socket.error().message);

  MonitorOptions mo;
  mo.setup = *setup;
  mo.verdicts = std::move(verdicts).value();
  // A calibration (or --threshold) sets the debounce thresholds, as in the replay.
  if (mo.verdicts) mo.thresholds = thresholds_of(*mo.verdicts, mo.thresholds);
  mo.backend = o.scoring.backend.backend;
  mo.fallback_backend = o.scoring.backend.fallback;
  mo.scorer = scorer_options(o.scoring.backend);
  mo.backpressure = Backpressure::block;  // the receive loop waits at most a frame's scoring
  auto monitor = Monitor::create(std::move(mo));
  if (!monitor) return failed(monitor.error().message);
  LiveMonitor live(**monitor, fmt::format("udp://{}:{}", at->address, at->port));

  g_stop = 0;
  std::signal(SIGINT, on_stop);
  std::signal(SIGTERM, on_stop);
  std::cerr << fmt::format("lidarq: monitor: listening on {}:{}\n", at->address, at->port);
  const auto start = Clock::now();
  const auto stale_after = std::chrono::duration<double>(o.stale_after);
  auto last_packet = Clock::now();
  bool heard = false, stale = false;
  std::string last_error;
  int errors_printed = 0;
  std::vector<uint8_t> buffer;
  int code = kExitOk;
  auto take_frames = [&] {
    while (auto f = (*stream)->pop())
      if (auto ok = live.submit(std::move(*f)); !ok) std::cerr << "lidarq: monitor: " << ok.error().message << '\n';
  };
  while (g_stop == 0) {
    if (o.duration > 0 && Clock::now() - start > std::chrono::duration<double>(o.duration)) break;
    auto got = socket->receive(buffer, 20);
    if (!got) {
      std::cerr << "lidarq: monitor: " << got.error().message << '\n';
      code = kExitFailed;
      break;
    }
    if (*got > 0) {
      last_packet = Clock::now();
      heard = true;
      if (stale) {
        stale = false;
        live.state_line("stale", live.state(), live.last_index() + 1, live.last_time());
      }
      auto ok = (*stream)->add(std::span<const uint8_t>(buffer.data(), *got), now_seconds());
      // Once per distinct problem, and not without end (junk may differ each time).
      if (!ok && ok.error().message != last_error && ++errors_printed <= 10) {
        last_error = ok.error().message;
        std::cerr << "lidarq: monitor: " << last_error << '\n';
      }
    } else if (heard && !stale && Clock::now() - last_packet > stale_after) {
      // Silence: the frame in progress is scored as it is, then the state is stale.
      (void)(*stream)->flush();
      take_frames();
      live.drain(std::chrono::milliseconds(5000));
      stale = true;
      live.state_line(live.state(), "stale", live.last_index(), live.last_time());
      if (o.exit_when_stale) break;
    }
    take_frames();
    live.drain();
  }
  (*monitor)->close();
  live.drain(std::chrono::milliseconds(5000));
  return code;
}

}  // namespace

Command add_monitor_command(CLI::App& parent) {
  auto o = std::make_shared<MonitorCliOptions>();
  CLI::App* app = parent.add_subcommand("monitor", "Score a live sensor's UDP stream (--udp)");
  app->footer(kFooter);
  add_scoring_options(*app, o->scoring);
  add_source_options(*app, o->sources);
  app->add_option("--udp", o->udp, "[ADDR:]PORT to listen on (the sensor's destination port)")
      ->required()
      ->group("Live");
  app->add_option("--stale-after", o->stale_after,
                  "Seconds of silence after which the state is stale (default 1)")
      ->group("Live");
  app->add_option("--duration", o->duration, "Stop after this many seconds (default: never)")
      ->group("Live");
  app->add_flag("--exit-when-stale", o->exit_when_stale,
                "Stop at the first stale state (a replay or a scripted check)")
      ->group("Live");
  app->add_option("--threshold", o->threshold,
                  "Judge each frame: anomalous below T, level 2 (ERROR), and T the debounce's "
                  "T_enter and T_exit; overrides the calibration of --config")
      ->group("Live");
  return {app, [o] { return run_monitor(*o); }};
}

}  // namespace lidarq::cli
