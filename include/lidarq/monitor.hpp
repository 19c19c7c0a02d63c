#pragma once
// The online health monitor: frames go in as the sensor delivers them (10-20 Hz), a debounced
// decision comes out per frame: nominal, degraded (scattered returns: rain, spray, fog, ...),
// no_returns (a blocked or dead sensor), or fault (the frame could not be scored at all).
//
// Pipeline (src/monitor/README.md has the details): submit() only moves the frame into a
// one-frame mailbox and returns. A staging thread takes it, projects point clouds onto the
// monitor's grid and checks the image, and hands it to a second one-frame slot; the scoring
// thread scores it. So the projection of frame k+1 overlaps the scoring (upload, dispatch,
// read-back on a device) of frame k. When a stage is behind, the OLDEST waiting frame is
// dropped and counted: for a health monitor the newest frame is the one that matters, and a
// bounded queue keeps latency bounded. The hysteresis counts scored frames; dropped frames give
// no evidence.
//
// Steady frames allocate nothing (cpu backend) for a caller that hands its buffers round:
// take_spare() gives back a cloud the monitor has projected, to fill with the next frame and
// submit (moved), and poll_into() / wait_for_into() swap the report into the caller's, whose
// strings and vectors the monitor fills again. Inside, frames travel in recycled slots that
// keep their images, the staging thread projects with its own Projector, the scorer collects
// into a kept result and reports wait in a ring. poll() and a submit of a fresh cloud still
// work as ever, allocating what they hand over.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "lidarq/calibration.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/frame_warning.hpp"
#include "lidarq/metric.hpp"
#include "lidarq/point_cloud.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/range_image.hpp"
#include "lidarq/result.hpp"
#include "lidarq/backend.hpp"
#include "lidarq/scorer.hpp"

namespace lidarq {

/// The monitor's decision about the sensor.
enum class HealthState {
  unknown,     // no frame scored yet
  nominal,     // scores above the thresholds
  degraded,    // D_enter consecutive low (or non-finite) scores, not yet D_exit good ones
  no_returns,  // consecutive frames without a single return: blocked or dead sensor
  fault,       // the last frame could not be scored by any backend (invalid input, device)
};
/// The state's name as reports and the replay tool print it.
const char* to_string(HealthState s);
/// The state as a ROS DiagnosticStatus level: nominal OK; degraded ERROR (D_enter frames below
/// T_enter, the calibration's ERROR threshold when the thresholds come from one); fault ERROR;
/// no_returns and unknown (nothing scored yet) STALE.
DiagnosticLevel diagnostic_level(HealthState s);


/// The thresholds and debounce counts of the state machine. Scores are the metric's frame
/// scores (low = anomalous); counts are in scored frames, not in time. The default thresholds
/// come from the real frames in ../shared/data with each sensor's preset (cpu backend): clear
/// KITTI 0.61-0.63, RADIATE fog 0.44-0.63, WADS heavy snow 0.36. They are a starting point;
/// calibrate them on the sensor's own clear-weather frames.
struct HealthThresholds {
  double enter_below = 0.45;  // T_enter: a score below it is evidence of degradation
  double exit_above = 0.50;   // T_exit >= T_enter: a score above it is evidence of recovery
  int enter_frames = 3;      // D_enter: consecutive low frames to enter degraded
  int exit_frames = 5;       // D_exit: consecutive good frames to go back to nominal
  int no_returns_frames = 2;   // consecutive no_returns frames to enter no_returns
  int returns_frames = 2;      // consecutive frames with returns to leave no_returns
};
/// Debounce thresholds from a verdict rule: T_enter its ERROR threshold, T_exit its WARN
/// threshold (or the ERROR one when it has none); the counts of `base`.
HealthThresholds thresholds_of(const VerdictRule& rule, HealthThresholds base = {});
/// Checks counts >= 1, finite thresholds and T_exit >= T_enter.
Status validate(const HealthThresholds& thresholds);

/// What one frame says about the sensor, as the state machine sees it.
struct FrameEvidence {
  enum class Kind { scored, no_returns, non_finite, failed } kind = Kind::failed;
  double score = 0.0;  // meaningful for `scored` only
};

/// The debounced state machine on its own: pure, single-threaded, driven one frame at a time.
/// The Monitor runs one; tools replaying logs offline can run one directly.
class HealthTracker {
 public:
  explicit HealthTracker(HealthThresholds thresholds) : t_(thresholds) {}

  /// Feeds one frame's evidence and returns the state after it.
  HealthState update(const FrameEvidence& evidence);
  /// The current state (unknown before the first frame).
  HealthState state() const { return state_; }

 private:
  HealthThresholds t_;
  HealthState state_ = HealthState::unknown;
  int low_streak_ = 0;      // consecutive frames below T_enter or non-finite
  int good_streak_ = 0;     // consecutive frames above T_exit
  int blocked_streak_ = 0;  // consecutive no_returns frames
  int returns_streak_ = 0;  // consecutive frames with returns (scored or non-finite)
};

/// Frame counts since the monitor started.
struct MonitorCounters {
  uint64_t submitted = 0;  // accepted by submit()
  uint64_t scored = 0;     // reached the scorer and produced a report (failed ones included)
  uint64_t dropped = 0;    // replaced by a newer frame before being scored
  uint64_t failed = 0;     // reports with state fault: no backend could score the frame
  uint64_t fallbacks = 0;  // times the monitor switched to the fallback backend
  uint64_t reports_dropped = 0;  // reports discarded because nobody polled (queue full)
};

/// The monitor's answer for one frame.
struct MonitorReport {
  uint64_t sequence = 0;   // 0-based submit order; gaps are dropped frames
  double timestamp = 0.0;  // as given to submit() (the sensor's clock, seconds)
  std::optional<FrameStatus> status;  // the scorer's status; empty when scoring failed
  std::optional<double> score;        // set when status is ok
  HealthState state = HealthState::unknown;     // the debounced state after this frame
  HealthState previous = HealthState::unknown;  // the state before it
  bool state_changed = false;                   // state != previous
  /// The backend and device that produced the score (nullopt and "" when none could).
  std::optional<Backend> backend;
  std::string device;
  /// Set when something went wrong with this frame even if it was scored: the primary backend
  /// could not be made or failed and the fallback (re)scored it, or the frame could not be
  /// scored (then state is fault). One line.
  std::string warning;
  std::optional<Error> error;  // why the frame could not be scored (state fault)
  /// This frame's verdict (lidarq/calibration.hpp) when MonitorOptions::verdicts is set:
  /// threshold, anomalous, percentile, level. The debounced state's level is
  /// diagnostic_level(state).
  std::optional<Verdict> verdict;
  /// The input checks' findings for the frame (input_checks.hpp), as records list them.
  std::vector<FrameWarning> warnings;
  /// Where the trouble is (trouble_phrase: "rain-like scatter in sectors 2-4, ground band"),
  /// for the message of a state change; "" when nothing stands out or the frame was not scored.
  std::string trouble;
  std::chrono::nanoseconds latency{0};     // submit() -> report ready
  std::chrono::nanoseconds projection{0};  // projecting the cloud (0 for range images)
  std::chrono::nanoseconds scoring{0};     // the scorer's calls for this frame, rescoring included
  MonitorCounters counters;                // the counts when this report was made
};

/// What submit() does when the pipeline is full.
enum class Backpressure {
  /// The newest frame replaces the frame waiting in a slot (counted as dropped); submit never
  /// waits. For live sensors.
  drop_oldest,
  /// submit() waits until the frame fits and no frame is ever dropped. For replaying logs
  /// offline, where every frame must be scored; never on the vehicle.
  block,
};

/// How to build a monitor.
struct MonitorOptions {
  HealthThresholds thresholds;
  /// How each frame is judged for its report's verdict (e.g. a calibration's rule); none: no
  /// verdicts. thresholds_of(rule) gives matching debounce thresholds.
  std::optional<VerdictRule> verdicts;
  /// How frames become images and are scored (lidarq/frame_setup.hpp): the grid point clouds
  /// are projected onto, rows from elevations or rings, the metric's configuration. Range
  /// images bring their own geometry. The default is the hdl64 preset's, as everywhere.
  FrameSetup setup = default_frame_setup();
  /// auto: a hardware Vulkan device when there is one, else cpu (choose_backend).
  Backend backend = Backend::automatic;
  /// Used for every frame after the primary backend fails with a device error
  /// (is_device_error), and from the start when the primary cannot be made for want of a
  /// device; failed frames are rescored with it (FallbackScorer). nullopt: no fallback (the
  /// frame's state is fault and the primary is used again for the next frame).
  std::optional<Backend> fallback_backend = Backend::cpu;
  /// Empty: make_scorer(backend, scorer).
  ScorerFactory scorer_factory;
  ScorerOptions scorer;
  /// Called on the scoring thread for every report, instead of queueing it for poll(). Keep it
  /// short: the next frame waits for it. The report is the one the scoring thread fills again
  /// for the next frame (so nothing is allocated for it): copy what outlives the call.
  std::function<void(const MonitorReport&)> on_report;
  Backpressure backpressure = Backpressure::drop_oldest;
  /// The most reports poll() can fall behind by; older ones are discarded and counted. The
  /// queue's slots, kept for reuse, grow to the most reports that waited at once.
  std::size_t max_queued_reports = 256;
};

/// Scores frames on its own threads and reports a debounced health state per frame. Thread-safe
/// for one producer (submit) and one consumer (poll / wait_for); other calls from either.
class Monitor {
 public:
  /// Checks the options and makes the scorer (here, so a missing device is known at start-up
  /// rather than at the first frame): the primary, or the fallback when the primary's device
  /// is missing (the first report's warning says so); starts the threads.
  static Result<std::unique_ptr<Monitor>> create(MonitorOptions options);
  /// Stops the threads; frames not yet scored are discarded.
  ~Monitor();
  Monitor(const Monitor&) = delete;
  Monitor& operator=(const Monitor&) = delete;

  /// Hands a cloud over to be projected and scored; returns at once (under
  /// Backpressure::block, once the frame fits). Fails only after close(). Move the cloud in:
  /// the monitor keeps its vectors, and once projected they are take_spare()'s.
  Status submit(PointCloud cloud, double timestamp);
  /// Hands a projected image over; fails at once for an image whose arrays do not match its
  /// geometry or whose size the cells do not divide, and after close(). Moved in, it replaces
  /// the image of an earlier frame, which take_spare(RangeImage&) then gives back.
  Status submit(RangeImage image, double timestamp);

  /// A cloud the monitor has projected, swapped into `cloud` with no points and its capacity
  /// kept, so the producer fills its next frame into memory that is already there (by
  /// push_back, or a reader's next_into) and submits it, moved: with poll_into, a steady
  /// stream then allocates nothing. False, and `cloud` left as it was, when none is free (the
  /// first frames; frames still being projected). What `cloud` held is discarded. The monitor
  /// keeps projected clouds for this (two at most) only once it has been called.
  bool take_spare(PointCloud& cloud);
  /// The same for submitted images: one that a newer submitted image replaced, swapped into
  /// `image` as it was (its pixels the old frame's: overwrite every one, or reset() it).
  bool take_spare(RangeImage& image);

  /// The oldest report not yet taken, if any.
  std::optional<MonitorReport> poll();
  /// Waits up to `timeout` for a report.
  std::optional<MonitorReport> wait_for(std::chrono::nanoseconds timeout);
  /// poll() into `out`: the oldest report is swapped into it, and `out`'s old strings and
  /// vectors go to the monitor, which fills a later report into them. A consumer that keeps
  /// one report and polls into it takes reports without allocating. False, `out` untouched,
  /// when none waits.
  bool poll_into(MonitorReport& out);
  /// wait_for() into `out`, as poll_into: false when no report came within `timeout`.
  bool wait_for_into(MonitorReport& out, std::chrono::nanoseconds timeout);
  /// Refuses further frames and waits until every accepted frame is scored or dropped; the
  /// reports stay available to poll().
  void close();

  /// The counts now.
  MonitorCounters counters() const;
  /// The debounced state after the last scored frame.
  HealthState state() const;
  /// The backend scoring now (the fallback after a fallback).
  Backend backend() const;
  /// What MonitorOptions::backend became and why ("auto: llvmpipe is a CPU device; ...").
  BackendChoice backend_choice() const;

 private:
  struct Impl;
  explicit Monitor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lidarq
