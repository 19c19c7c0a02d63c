#pragma once
// The monitor's scorer with its fallback: the primary backend until it fails with a device
// error, then the fallback backend for good, the failed frames rescored. Frames go through
// Scorer::start / collect, so with the Vulkan backend the next frame uploads while this one
// computes.

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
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
  std::chrono::nanoseconds elapsed{0};  // time inside the scorer's calls, every attempt
};

/// Not thread-safe: used by the scoring thread only.
class ScoringChain {
 public:
  ScoringChain(std::unique_ptr<Scorer> primary, std::string fallback_backend,
               ScorerFactory factory)
      : active_(std::move(primary)), fallback_(std::move(fallback_backend)),
        factory_(std::move(factory)) {}

  /// True when start() may take another frame before the oldest is collected: the active
  /// backend's max_in_flight() (2 on Vulkan, 1 on host backends, which score inside start).
  bool can_start() const;
  /// True when the active backend can have a second frame in flight (it computes while the
  /// caller goes on); host backends score inside start(), so starting ahead gains nothing.
  bool overlaps() const { return active_->max_in_flight() > 1; }
  /// Starts a frame on the active backend. The chain keeps the image until the frame is
  /// collected, to rescore it on the fallback if the device fails meanwhile.
  void start(RangeImage image, const MetricConfig& config);
  /// Frames started and not yet collected.
  std::size_t in_flight() const { return frames_.size(); }
  /// Finishes the oldest started frame, switching to the fallback on a device error.
  ChainResult collect();
  /// The active backend's name.
  std::string backend() const { return active_->backend(); }

 private:
  struct Frame {
    RangeImage image;
    MetricConfig config;
    std::optional<Ticket> ticket;  // in flight on the scorer of `generation`
    uint64_t generation = 0;
    ChainResult result;            // final when !ticket
  };

  // After a device error: makes the fallback the active scorer (a new generation) and says so
  // in `out`; false when there is none or it cannot be made.
  bool fall_back(const Error& error, ChainResult& out);
  // Scores `frame` synchronously on the active scorer into `out`.
  void score_now(const Frame& frame, ChainResult& out);

  std::unique_ptr<Scorer> active_;
  std::string fallback_;  // empty once used, or when there is none
  ScorerFactory factory_;
  std::deque<Frame> frames_;  // started, in start order
  uint64_t generation_ = 0;   // bumped when active_ is replaced; older tickets are void
};

}  // namespace lidarq::monitor
