#pragma once
// A scorer that survives its device: when the chosen backend cannot be made for want of a
// device, or fails mid-run with a device fault (lost device, Vulkan error, out of memory), it
// warns once on stderr and goes on with the `cpu` backend, scoring the failed frame again. A
// long offline scan then finishes, and each record's backend/device says which produced it.

#include <memory>
#include <string>

#include "lidarq/scorer.hpp"
#include "options.hpp"

namespace lidarq::cli {

class FallbackScorer {
 public:
  /// The backend's scorer, or the cpu one (with a warning) when the backend's cannot be made
  /// because of a device fault; other errors are returned.
  static Result<FallbackScorer> make(const std::string& backend, const ScorerOptions& options);

  /// Scores a frame; on a device fault switches to cpu for the rest of the run and rescores.
  Result<FrameScore> score(const RangeImage& image, const MetricConfig& config);

  const Scorer& current() const { return *scorer_; }
  bool fell_back() const { return fell_back_; }

 private:
  Status fall_back(const Error& why);

  std::unique_ptr<Scorer> scorer_;
  bool fell_back_ = false;
};

}  // namespace lidarq::cli
