#include <fmt/format.h>

#include "cpu/cpu_scorer.hpp"
#include "lidarq/scorer.hpp"
#include "vulkan/vulkan_scorer.hpp"

namespace lidarq {

Result<std::vector<FrameScore>> Scorer::score_batch(std::span<const RangeImage> images,
                                                    const MetricConfig& config) {
  std::vector<FrameScore> out;
  out.reserve(images.size());
  for (const RangeImage& image : images) {
    auto s = score(image, config);
    if (!s) return s.error();
    out.push_back(std::move(s).value());
  }
  return out;
}

Result<Ticket> Scorer::start(const RangeImage& image, const MetricConfig& config) {
  if (static_cast<int>(finished_.size()) >= max_in_flight())
    return fail(Errc::invalid_argument,
                fmt::format("{} frame(s) started and not collected; collect one first",
                            finished_.size()));
  const Ticket ticket{next_ticket_++};
  finished_.push_back({ticket.id, score(image, config)});
  return ticket;
}

Result<FrameScore> Scorer::collect(Ticket ticket) {
  if (finished_.empty() || finished_.front().id != ticket.id)
    return fail(Errc::invalid_argument,
                "collect: not the oldest frame in flight (frames are collected in start order)");
  Result<FrameScore> out = std::move(finished_.front().score);
  finished_.pop_front();
  return out;
}

bool is_device_error(Errc code) {
  return code == Errc::no_device || code == Errc::vulkan || code == Errc::device_lost ||
         code == Errc::out_of_memory;
}

std::vector<std::string> scorer_backends() { return {"reference", "cpu", "vulkan"}; }

Result<std::unique_ptr<Scorer>> make_scorer(const std::string& backend,
                                            const ScorerOptions& options) {
  if (backend == "reference") return make_reference_scorer();
  if (backend == "cpu") return make_cpu_scorer();
  if (backend == "vulkan") return make_vulkan_scorer(options);
  return fail(Errc::invalid_argument,
              fmt::format("unknown backend '{}' (choose from: {})", backend,
                          fmt::join(scorer_backends(), ", ")));
}

}  // namespace lidarq
