// HostTickets and SyncScorer (lidarq/sync_scorer.hpp).

#include "lidarq/sync_scorer.hpp"

#include <algorithm>
#include <utility>

#include <fmt/format.h>

namespace lidarq {

HostTickets::HostTickets(int capacity)
    : capacity_(std::max(1, capacity)), ring_(static_cast<std::size_t>(capacity_)) {}

Result<Ticket> HostTickets::push(Result<FrameScore> score) {
  if (full())
    return fail(Errc::invalid_argument,
                fmt::format("{} frame(s) started and not collected; collect one first", count_));
  const Ticket ticket{next_id_++};
  Finished& slot = ring_[static_cast<std::size_t>((head_ + count_) % capacity_)];
  slot.id = ticket.id;
  slot.score = std::move(score);
  ++count_;
  return ticket;
}

Result<FrameScore> HostTickets::pop(Ticket ticket) {
  Finished& front = ring_[static_cast<std::size_t>(head_)];
  if (count_ == 0 || front.id != ticket.id)
    return fail(Errc::invalid_argument,
                "collect: not the oldest frame in flight (frames are collected in start order)");
  Result<FrameScore> out = std::move(front.score);
  front.score = Error{};
  head_ = (head_ + 1) % capacity_;
  --count_;
  return out;
}

FrameScore HostTickets::take_spare() {
  if (spare_.empty()) return FrameScore{};
  FrameScore out = std::move(spare_.back());
  spare_.pop_back();
  return out;
}

void HostTickets::give_back(FrameScore&& score) {
  if (spare_.size() < static_cast<std::size_t>(capacity_)) {
    if (spare_.capacity() == 0) spare_.reserve(static_cast<std::size_t>(capacity_));
    spare_.push_back(std::move(score));
  }
}

Result<Ticket> SyncScorer::start(const RangeImage& image, const MetricConfig& config) {
  if (tickets_.full()) return tickets_.push(Error{});  // the full ring's error, nothing scored
  FrameScore into = tickets_.take_spare();
  if (auto ok = score_into(image, config, into); !ok) return tickets_.push(ok.error());
  return tickets_.push(std::move(into));
}

Status SyncScorer::collect_into(Ticket ticket, FrameScore& out) {
  auto score = tickets_.pop(ticket);
  if (!score) return score.error();
  std::swap(out, *score);
  tickets_.give_back(std::move(*score));  // the caller's old vectors, scored into next
  return {};
}

}  // namespace lidarq
