// The monitor's fallback from a failing device to the host (scoring_chain.hpp).

#include "monitor/scoring_chain.hpp"

#include <fmt/format.h>

namespace lidarq::monitor {

namespace {

using Clock = std::chrono::steady_clock;

// Runs one scorer call, adding its time to `elapsed`.
template <class Call>
auto timed(std::chrono::nanoseconds& elapsed, Call call) {
  const auto t0 = Clock::now();
  auto r = call();
  elapsed += Clock::now() - t0;
  return r;
}

}  // namespace

bool ScoringChain::can_start() const {
  return static_cast<int>(frames_.size()) < active_->max_in_flight();
}

bool ScoringChain::fall_back(const Error& error, ChainResult& out) {
  out.warning = fmt::format("backend {} failed ({}: {})", active_->backend(),
                            errc_name(error.code), error.message);
  if (fallback_.empty() || !is_device_error(error.code)) {
    out.warning.clear();
    return false;
  }
  auto made = factory_(fallback_);
  if (!made) {
    // Keep the primary: the next frame tries it again (a vulkan error may be transient), and
    // the fallback is tried again after it.
    out.warning += fmt::format("; fallback {} could not be made: {}", fallback_,
                               made.error().message);
    return false;
  }
  active_ = std::move(made).value();  // the failed scorer (and its frames in flight) goes
  ++generation_;
  fallback_.clear();
  out.fell_back = true;
  out.warning += fmt::format("; switched to {} for this and later frames", active_->backend());
  return true;
}

void ScoringChain::score_now(const Frame& frame, ChainResult& out) {
  out.backend = active_->backend();
  out.score = timed(out.elapsed, [&] { return active_->score(frame.image, frame.config); });
  if (!out.score.ok()) out.backend.clear();
}

void ScoringChain::start(RangeImage image, const MetricConfig& config) {
  Frame& f = frames_.emplace_back();
  f.image = std::move(image);
  f.config = config;
  f.generation = generation_;
  f.result.backend = active_->backend();
  auto t = timed(f.result.elapsed, [&] { return active_->start(f.image, f.config); });
  if (t.ok()) {
    f.ticket = *t;
    return;
  }
  // Not started: the result is final now, rescored on the fallback if the device failed.
  const Error error = t.error();
  f.result.score = error;
  if (fall_back(error, f.result)) {
    score_now(f, f.result);
  } else if (!f.result.warning.empty()) {
    f.result.backend.clear();
  }
}

ChainResult ScoringChain::collect() {
  if (frames_.empty()) {
    ChainResult none;
    none.score = fail(Errc::internal, "collect: no frame in flight");
    return none;
  }
  Frame f = std::move(frames_.front());
  frames_.pop_front();
  ChainResult out = std::move(f.result);
  if (!f.ticket) return out;
  if (f.generation != generation_) {
    // Started on a scorer that has since failed and been replaced: rescore on the fallback.
    out.warning = fmt::format("backend {} failed before this frame finished; rescored on {}",
                              out.backend, active_->backend());
    score_now(f, out);
    return out;
  }
  out.score = timed(out.elapsed, [&] { return active_->collect(*f.ticket); });
  if (out.score.ok()) return out;
  if (fall_back(out.score.error(), out))
    score_now(f, out);
  else if (!out.warning.empty())
    out.backend.clear();
  return out;
}

}  // namespace lidarq::monitor
