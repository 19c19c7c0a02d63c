// The monitor's fallback from a failing device to the host (scoring_chain.hpp).

#include "monitor/scoring_chain.hpp"

#include <fmt/format.h>

namespace lidarq::monitor {

bool is_device_error(Errc code) {
  return code == Errc::device_lost || code == Errc::vulkan || code == Errc::out_of_memory;
}

namespace {

using Clock = std::chrono::steady_clock;

// Times one scorer call into `elapsed`.
Result<FrameScore> timed_score(Scorer& scorer, const RangeImage& image,
                               const MetricConfig& config, std::chrono::nanoseconds& elapsed) {
  const auto t0 = Clock::now();
  auto r = scorer.score(image, config);
  elapsed += Clock::now() - t0;
  return r;
}

}  // namespace

ChainResult ScoringChain::score(const RangeImage& image, const MetricConfig& config) {
  ChainResult out;
  out.backend = active_->backend();
  out.score = timed_score(*active_, image, config, out.elapsed);
  if (out.score.ok() || fallback_.empty() || !is_device_error(out.score.error().code))
    return out;

  const Error first = out.score.error();
  out.warning = fmt::format("backend {} failed ({}: {})", out.backend, errc_name(first.code),
                            first.message);
  auto made = factory_(fallback_);
  if (!made) {
    // Keep the primary: the next frame tries it again (a vulkan error may be transient), and
    // the fallback is tried again after it.
    out.warning += fmt::format("; fallback {} could not be made: {}", fallback_,
                               made.error().message);
    out.backend.clear();
    return out;
  }
  active_ = std::move(made).value();
  fallback_.clear();
  out.fell_back = true;
  out.backend = active_->backend();
  out.warning += fmt::format("; switched to {} for this and later frames", out.backend);
  out.score = timed_score(*active_, image, config, out.elapsed);
  if (!out.score.ok()) out.backend.clear();
  return out;
}

}  // namespace lidarq::monitor
