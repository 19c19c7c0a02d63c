#pragma once
// Scorers: the metric computed by one backend. `reference` is the plain double-precision
// definition and the oracle for every other path; `vulkan` runs it on any Vulkan device;
// `cpu` is the multithreaded matrix form for machines without one.

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "lidarq/metric.hpp"
#include "lidarq/range_image.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

class ValidationLog;

/// Scores range images. One scorer keeps its device, pipelines and buffers across frames.
/// Not thread-safe: use one scorer per thread.
class Scorer {
 public:
  virtual ~Scorer() = default;
  /// Scores one frame.
  virtual Result<FrameScore> score(const RangeImage& image, const MetricConfig& config) = 0;
  /// Scores several frames; backends that can batch override it (the default loops).
  virtual Result<std::vector<FrameScore>> score_batch(std::span<const RangeImage> images,
                                                      const MetricConfig& config);
  /// The backend's name as --backend spells it.
  virtual std::string backend() const = 0;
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
};

/// The names make_scorer accepts.
std::vector<std::string> scorer_backends();

/// Builds a scorer by backend name ("reference", "vulkan", "cpu"; see scorer_backends()).
Result<std::unique_ptr<Scorer>> make_scorer(const std::string& backend,
                                            const ScorerOptions& options = {});

/// The plain definition in double precision (Eigen); slow and obviously right.
std::unique_ptr<Scorer> make_reference_scorer();

}  // namespace lidarq
