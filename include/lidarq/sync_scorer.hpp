#pragma once
// start/collect for scorers that score synchronously: the score is computed inside start()
// and waits, under its ticket, to be collected. The host backends (reference, cpu) and test
// fakes use it; the Vulkan scorer has its own, with frames really in flight.

#include <cstdint>
#include <deque>

#include "lidarq/scorer.hpp"

namespace lidarq {

/// Finished scores waiting to be collected, in start order, at most `capacity` of them.
class HostTickets {
 public:
  explicit HostTickets(int capacity = 1) : capacity_(capacity) {}
  /// Files a finished score; fails when `capacity` frames wait already.
  Result<Ticket> push(Result<FrameScore> score);
  /// The oldest score; fails for any other ticket (frames are collected in start order).
  Result<FrameScore> pop(Ticket ticket);
  int capacity() const { return capacity_; }

 private:
  struct Finished {
    uint64_t id;
    Result<FrameScore> score;
  };
  int capacity_;
  std::deque<Finished> finished_;
  uint64_t next_id_ = 1;
};

/// A Scorer whose start() scores the frame at once: derived classes write score() (and
/// score_batch() where they batch), backend() and device().
class SyncScorer : public Scorer {
 public:
  Result<Ticket> start(const RangeImage& image, const MetricConfig& config) override {
    return tickets_.push(score(image, config));
  }
  Result<FrameScore> collect(Ticket ticket) override { return tickets_.pop(ticket); }
  int max_in_flight() const override { return tickets_.capacity(); }

 private:
  HostTickets tickets_;
};

}  // namespace lidarq
