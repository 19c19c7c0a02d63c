#pragma once
// start/collect for scorers that score synchronously: the score is computed inside start()
// and waits, under its ticket, to be collected. The host backends (reference, cpu) and test
// fakes use it; the Vulkan scorer has its own, with frames really in flight.

#include <cstdint>
#include <vector>

#include "lidarq/scorer.hpp"

namespace lidarq {

/// Finished scores waiting to be collected, in start order, at most `capacity` of them, in a
/// ring that never allocates once full; and the FrameScores handed back by collect_into, to
/// be scored into again, so that a steady stream of frames allocates nothing here.
class HostTickets {
 public:
  explicit HostTickets(int capacity = 1);
  /// Files a finished score; fails when `capacity` frames wait already.
  Result<Ticket> push(Result<FrameScore> score);
  /// The oldest score; fails for any other ticket (frames are collected in start order).
  Result<FrameScore> pop(Ticket ticket);
  int capacity() const { return capacity_; }
  /// True when `capacity` frames wait.
  bool full() const { return count_ >= capacity_; }
  /// A FrameScore to score into: one given back, with its vectors' memory, or a new one.
  FrameScore take_spare();
  /// Keeps `score`'s memory for take_spare (at most `capacity` are kept).
  void give_back(FrameScore&& score);

 private:
  struct Finished {
    uint64_t id = 0;
    Result<FrameScore> score = Error{};
  };
  int capacity_;
  std::vector<Finished> ring_;  // capacity_ entries; count_ of them from head_ wait
  int head_ = 0, count_ = 0;
  std::vector<FrameScore> spare_;
  uint64_t next_id_ = 1;
};

/// A Scorer whose start() scores the frame at once: derived classes write score() (and
/// score_into() and score_batch() where they do better than the defaults), backend() and
/// device(). start/collect_into allocate nothing in steady state where score_into does not.
class SyncScorer : public Scorer {
 public:
  Result<Ticket> start(const RangeImage& image, const MetricConfig& config) override;
  Result<FrameScore> collect(Ticket ticket) override { return tickets_.pop(ticket); }
  Status collect_into(Ticket ticket, FrameScore& out) override;
  int max_in_flight() const override { return tickets_.capacity(); }

 private:
  HostTickets tickets_;
};

}  // namespace lidarq
