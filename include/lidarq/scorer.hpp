#pragma once
// Scorers: the metric computed by one backend. `reference` is the plain double-precision
// definition and the oracle for every other path; `vulkan` runs it on any Vulkan device;
// `cpu` is the multithreaded matrix form for machines without one. Scorer is an interface
// only: host backends take their start/collect from SyncScorer (sync_scorer.hpp), and
// FallbackScorer (fallback_scorer.hpp) wraps one backend with another for device failures.

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "lidarq/backend.hpp"
#include "lidarq/metric.hpp"
#include "lidarq/range_image.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

class ValidationLog;

/// A frame handed to Scorer::start and not yet collected.
struct Ticket {
  uint64_t id = 0;
};

/// Scores range images. One scorer keeps its device, pipelines and buffers across frames.
/// Not thread-safe: use one scorer per thread.
class Scorer {
 public:
  virtual ~Scorer() = default;
  /// Scores one frame.
  virtual Result<FrameScore> score(const RangeImage& image, const MetricConfig& config) = 0;
  /// score() into `out`, reusing its vectors: a caller that keeps one FrameScore across
  /// frames is scored without allocating a result (cpu and vulkan; the default moves score()'s
  /// result into `out`). On failure `out` is unspecified.
  virtual Status score_into(const RangeImage& image, const MetricConfig& config, FrameScore& out);
  /// Scores several frames; backends that can batch override it (the default loops).
  virtual Result<std::vector<FrameScore>> score_batch(std::span<const RangeImage> images,
                                                      const MetricConfig& config);
  /// Starts scoring a frame and, where the backend can, returns before the score exists: the
  /// Vulkan scorer uploads and submits here and the device computes while the caller goes on,
  /// so a second frame can be uploaded while the first computes (double buffering). Host
  /// backends score inside start(). The image is copied; it may die once start() returns.
  /// At most max_in_flight() frames may be started and not yet collected. A frame's error can
  /// come from either call: Vulkan refuses a bad image or a lost device at start(), host
  /// backends return a ticket and report the error at collect().
  virtual Result<Ticket> start(const RangeImage& image, const MetricConfig& config) = 0;
  /// Waits for a started frame and returns its score. Frames are collected in start order.
  /// After a device loss every frame still in flight is reported lost.
  virtual Result<FrameScore> collect(Ticket ticket) = 0;
  /// collect() into `out`, reusing its vectors as score_into does (vulkan; the default moves
  /// collect()'s result into `out`).
  virtual Status collect_into(Ticket ticket, FrameScore& out);
  /// How many frames start() takes before one must be collected (1 for host backends).
  virtual int max_in_flight() const = 0;
  /// The backend the scores come from (never Backend::automatic).
  virtual Backend backend() const = 0;
  /// The device the scores come from ("cpu" for host backends).
  virtual std::string device() const = 0;
};

/// How to build a scorer.
struct ScorerOptions {
  /// Vulkan device by index or by a case-insensitive substring of its name; empty: the
  /// LIDARQ_DEVICE environment variable, else the best device (docs/DEVICES in devices.hpp).
  std::string device;
  /// Enable VK_LAYER_KHRONOS_validation and record every message into this log.
  std::shared_ptr<ValidationLog> validation;
  /// The cpu backend's threads, the calling one included; 0: one per core.
  int cpu_threads = 0;
};

/// Builds a scorer for a backend (never Backend::automatic); tests inject fakes through it.
using ScorerFactory = std::function<Result<std::unique_ptr<Scorer>>(Backend backend)>;

/// True for the errors of a device rather than of the frame (no_device, vulkan, device_lost,
/// out_of_memory): the ones where scoring on a host backend instead helps.
bool is_device_error(Errc code);

/// Builds a scorer; Backend::automatic is resolved first (resolve_backend in backend.hpp).
Result<std::unique_ptr<Scorer>> make_scorer(Backend backend, const ScorerOptions& options = {});
/// The same for a backend name (parse_backend), for options read as text.
Result<std::unique_ptr<Scorer>> make_scorer(std::string_view backend,
                                            const ScorerOptions& options = {});

/// The plain definition in double precision (Eigen); slow and obviously right.
std::unique_ptr<Scorer> make_reference_scorer();

}  // namespace lidarq
