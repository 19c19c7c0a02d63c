// HostTickets (lidarq/sync_scorer.hpp).

#include "lidarq/sync_scorer.hpp"

#include <fmt/format.h>

namespace lidarq {

Result<Ticket> HostTickets::push(Result<FrameScore> score) {
  if (static_cast<int>(finished_.size()) >= capacity_)
    return fail(Errc::invalid_argument,
                fmt::format("{} frame(s) started and not collected; collect one first",
                            finished_.size()));
  const Ticket ticket{next_id_++};
  finished_.push_back({ticket.id, std::move(score)});
  return ticket;
}

Result<FrameScore> HostTickets::pop(Ticket ticket) {
  if (finished_.empty() || finished_.front().id != ticket.id)
    return fail(Errc::invalid_argument,
                "collect: not the oldest frame in flight (frames are collected in start order)");
  Result<FrameScore> out = std::move(finished_.front().score);
  finished_.pop_front();
  return out;
}

}  // namespace lidarq
