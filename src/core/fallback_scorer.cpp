// The primary backend until a device error, then the fallback for good (fallback_scorer.hpp).

#include "lidarq/fallback_scorer.hpp"

#include <fmt/format.h>

namespace lidarq {

Result<std::unique_ptr<FallbackScorer>> FallbackScorer::create(Backend requested,
                                                               FallbackOptions options) {
  std::unique_ptr<FallbackScorer> s(new FallbackScorer());
  s->factory_ = options.factory ? std::move(options.factory)
                                : [so = options.scorer](Backend b) { return make_scorer(b, so); };
  s->choice_ = resolve_backend(requested, device_selector(options.scorer.device));
  if (!s->choice_.warning.empty()) s->warning_ = s->choice_.warning;
  const Backend primary = s->choice_.backend;
  if (options.fallback != primary) s->fallback_ = options.fallback;
  auto made = s->factory_(primary);
  if (made && !*made) return fail(Errc::internal, "the scorer factory returned null");
  if (made) {
    s->active_ = std::move(made).value();
    return s;
  }
  const Error& e = made.error();
  if (!s->fallback_ || !is_device_error(e.code))
    return e.with_context(fmt::format("backend {}", to_string(primary)));
  const Backend fallback = *s->fallback_;
  auto second = s->factory_(fallback);
  if (!second || !*second)
    return fail(e.code, fmt::format("backend {}: {}; fallback {}: {}", to_string(primary),
                                    e.message, to_string(fallback),
                                    second ? "the factory returned null" : second.error().message));
  s->active_ = std::move(second).value();
  s->fallback_.reset();
  s->switched_ = true;
  s->warning_ = fmt::format("backend {} could not be made ({}: {}); scoring on the {} backend",
                            to_string(primary), errc_name(e.code), e.message, to_string(fallback));
  s->choice_.backend = fallback;
  s->choice_.reason += fmt::format("; {} could not be made, {} instead", to_string(primary),
                                   to_string(fallback));
  return s;
}

int FallbackScorer::max_in_flight() const { return active_->max_in_flight(); }
Backend FallbackScorer::backend() const { return active_->backend(); }
std::string FallbackScorer::device() const { return active_->device(); }

std::optional<std::string> FallbackScorer::take_warning() {
  std::optional<std::string> w = std::move(warning_);
  warning_.reset();
  return w;
}

ScoredFrame FallbackScorer::on_active(Result<FrameScore> score) const {
  return ScoredFrame{std::move(score), active_->backend(), active_->device(), {}};
}

bool FallbackScorer::fall_back(const Error& error, ScoredFrame& out) {
  if (!fallback_ || !is_device_error(error.code)) return false;
  const std::string failed = fmt::format("backend {} failed ({}: {})", to_string(active_->backend()),
                                         errc_name(error.code), error.message);
  auto made = factory_(*fallback_);
  if (!made || !*made) {
    // Keep the primary: the next frame tries it again (a Vulkan error may be transient), and
    // the fallback is tried again after it.
    out.warning = fmt::format("{}; fallback {} could not be made: {}", failed,
                              to_string(*fallback_),
                              made ? "the factory returned null" : made.error().message);
    return false;
  }
  active_ = std::move(made).value();  // the failed scorer, and its frames in flight, go
  ++generation_;
  fallback_.reset();
  switched_ = true;
  out.warning = fmt::format("{}; switched to {} for this and later frames", failed,
                            to_string(active_->backend()));
  warning_ = out.warning;
  return true;
}

void FallbackScorer::score_now(const RangeImage& image, const MetricConfig& config,
                               ScoredFrame& out) {
  std::string warning = std::move(out.warning);
  out = on_active(active_->score(image, config));
  out.warning = std::move(warning);
}

ScoredFrame FallbackScorer::score_frame(const RangeImage& image, const MetricConfig& config) {
  ScoredFrame out = on_active(active_->score(image, config));
  if (!out.score && fall_back(out.score.error(), out)) score_now(image, config, out);
  return out;
}

Result<FrameScore> FallbackScorer::score(const RangeImage& image, const MetricConfig& config) {
  return score_frame(image, config).score;
}

Result<std::vector<FrameScore>> FallbackScorer::score_batch(std::span<const RangeImage> images,
                                                            const MetricConfig& config) {
  auto scored = active_->score_batch(images, config);
  ScoredFrame noted;
  if (!scored && fall_back(scored.error(), noted)) return active_->score_batch(images, config);
  if (!scored && !noted.warning.empty()) return fail(scored.error().code, noted.warning);
  return scored;
}

Result<Ticket> FallbackScorer::start(const RangeImage& image, const MetricConfig& config) {
  return start_frame(keeps_images() ? RangeImage(image) : RangeImage{}, &image, config);
}

Result<Ticket> FallbackScorer::start(RangeImage&& image, const MetricConfig& config) {
  if (!keeps_images()) return start_frame(RangeImage{}, &image, config);
  return start_frame(std::move(image), nullptr, config);
}

Result<Ticket> FallbackScorer::start_frame(RangeImage kept, const RangeImage* image,
                                           const MetricConfig& config) {
  if (static_cast<int>(frames_.size()) >= max_in_flight())
    return fail(Errc::invalid_argument,
                fmt::format("{} frame(s) started and not collected; collect one first",
                            frames_.size()));
  Frame& f = frames_.emplace_back();
  f.id = next_id_++;
  f.image = std::move(kept);
  f.config = config;
  f.generation = generation_;
  f.started_on = active_->backend();
  const RangeImage& frame = image ? *image : f.image;
  auto t = active_->start(frame, config);
  if (t) {
    f.ticket = *t;
    return Ticket{f.id};
  }
  // Not started: the result is final now, rescored on the fallback if the device failed.
  f.result = on_active(t.error());
  if (fall_back(t.error(), f.result)) score_now(frame, config, f.result);
  return Ticket{f.id};
}

ScoredFrame FallbackScorer::collect_frame(Ticket ticket) {
  if (frames_.empty() || frames_.front().id != ticket.id)
    return on_active(fail(Errc::invalid_argument, "collect: not the oldest frame in flight "
                                                  "(frames are collected in start order)"));
  Frame f = std::move(frames_.front());
  frames_.pop_front();
  if (!f.ticket) return std::move(f.result);
  ScoredFrame out;
  if (f.generation != generation_) {
    // Started on a scorer that has since failed and been replaced: rescore on the fallback.
    out.warning = fmt::format("backend {} failed before this frame finished; rescored on {}",
                              to_string(f.started_on), to_string(active_->backend()));
    score_now(f.image, f.config, out);
    return out;
  }
  out = on_active(active_->collect(*f.ticket));
  if (!out.score && fall_back(out.score.error(), out)) score_now(f.image, f.config, out);
  return out;
}

Result<FrameScore> FallbackScorer::collect(Ticket ticket) { return collect_frame(ticket).score; }

}  // namespace lidarq
