#pragma once
// The monitor's scorer with its fallback: the primary backend until it fails with a device
// error, then the fallback backend for good, the failed frame rescored.

#include <chrono>
#include <memory>
#include <string>

#include "lidarq/monitor.hpp"

namespace lidarq::monitor {

/// One frame's outcome: the score (or why there is none), which backend gave it, and what went
/// wrong on the way.
struct ChainResult {
  Result<FrameScore> score = fail(Errc::internal, "not scored");
  std::string backend;
  std::string warning;
  bool fell_back = false;
  std::chrono::nanoseconds elapsed{0};  // time inside Scorer::score, every attempt
};

/// True for the errors after which the device, not the frame, is suspect.
bool is_device_error(Errc code);

/// Not thread-safe: used by the scoring thread only.
class ScoringChain {
 public:
  ScoringChain(std::unique_ptr<Scorer> primary, std::string fallback_backend,
               ScorerFactory factory)
      : active_(std::move(primary)), fallback_(std::move(fallback_backend)),
        factory_(std::move(factory)) {}

  /// Scores with the active backend, switching to the fallback on a device error.
  ChainResult score(const RangeImage& image, const MetricConfig& config);
  /// The active backend's name.
  std::string backend() const { return active_->backend(); }

 private:
  std::unique_ptr<Scorer> active_;
  std::string fallback_;  // empty once used, or when there is none
  ScorerFactory factory_;
};

}  // namespace lidarq::monitor
