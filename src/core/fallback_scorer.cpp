// The primary backend until a device error, then the fallback for good (fallback_scorer.hpp).

#include "lidarq/fallback_scorer.hpp"

#include <fmt/format.h>

#include "vulkan/vulkan_scorer.hpp"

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

const char* to_string(Projection p) {
  switch (p) {
    case Projection::host: return "host";
    case Projection::device: return "device";
    case Projection::automatic: return "auto";
  }
  return "?";
}

std::optional<Projection> parse_projection(const std::string& name) {
  for (Projection p : {Projection::host, Projection::device, Projection::automatic})
    if (name == to_string(p)) return p;
  return std::nullopt;
}

bool FallbackScorer::projects_on_device(Projection request) const {
  const auto* device = dynamic_cast<const VulkanScorer*>(active_.get());
  if (request == Projection::host || !device || !device->device_info().shader_float64)
    return false;
  return request == Projection::device || device->device_info().type != DeviceType::cpu;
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

Result<FallbackScorer::Frame*> FallbackScorer::new_frame(const MetricConfig& config) {
  if (static_cast<int>(frames_.size()) >= max_in_flight())
    return fail(Errc::invalid_argument,
                fmt::format("{} frame(s) started and not collected; collect one first",
                            frames_.size()));
  // A slot of an earlier frame, its memory kept: every field but the image (which the start
  // sets or leaves unused) is set anew.
  Frame& f = frames_.push();
  f.id = next_id_++;
  f.config = config;
  f.ticket.reset();
  f.generation = generation_;
  f.started_on = active_->backend();
  f.result = ScoredFrame{};
  f.points = nullptr;
  f.geometry = nullptr;
  f.on_device = false;
  return &f;
}

Result<Ticket> FallbackScorer::start_frame(RangeImage kept, const RangeImage* image,
                                           const MetricConfig& config) {
  auto made = new_frame(config);
  if (!made) return made.error();
  Frame& f = **made;
  f.image = std::move(kept);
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

Status FallbackScorer::project_on_host(const Frame& f) {
  if (!projector_) projector_ = std::make_unique<Projector>();
  SetupFrame& frame = *f.points;
  frame.stats = {};
  frame.projected = true;
  return projector_->project(*frame.cloud, *f.geometry, nullptr, frame.image, &frame.stats);
}

void FallbackScorer::rescore(const Frame& f, ScoredFrame& out) {
  if (f.points && f.on_device)
    if (auto ok = project_on_host(f); !ok) {
      std::string warning = std::move(out.warning);
      out = on_active(ok.error());
      out.warning = std::move(warning);
      return;
    }
  score_now(f.points ? f.points->image : f.image, f.config, out);
}

Result<Ticket> FallbackScorer::start_points(SetupFrame& frame, const ImageGeometry& geometry,
                                            const MetricConfig& config) {
  if (!frame.cloud)
    return fail(Errc::invalid_argument, "start_points: the frame holds no points to project");
  auto made = new_frame(config);
  if (!made) return made.error();
  Frame& f = **made;
  f.points = &frame;
  f.geometry = &geometry;
  if (auto* device = dynamic_cast<VulkanScorer*>(active_.get())) {
    auto t = device->start_points(*frame.cloud, geometry, config, /*read_back_image=*/true);
    if (t) {
      f.ticket = *t;
      f.on_device = true;
      return Ticket{f.id};
    }
    if (t.error().code != Errc::unsupported) {
      // The device failed: on the fallback, from the host's projection, or not at all.
      f.result = on_active(t.error());
      f.on_device = true;
      if (fall_back(t.error(), f.result)) rescore(f, f.result);
      f.on_device = false;
      return Ticket{f.id};
    }
  }
  // A scorer that cannot project this cloud: the host projects it, the scorer scores it.
  if (auto ok = project_on_host(f); !ok) {
    f.result = on_active(ok.error());
    return Ticket{f.id};
  }
  auto t = active_->start(frame.image, config);
  if (t) {
    f.ticket = *t;
    return Ticket{f.id};
  }
  f.result = on_active(t.error());
  if (fall_back(t.error(), f.result)) score_now(frame.image, config, f.result);
  return Ticket{f.id};
}

ScoredFrame FallbackScorer::collect_frame(Ticket ticket) {
  ScoredFrame out;
  collect_frame_into(ticket, out);
  return out;
}

void FallbackScorer::collect_frame_into(Ticket ticket, ScoredFrame& out) {
  if (frames_.empty() || frames_.front().id != ticket.id) {
    out = on_active(fail(Errc::invalid_argument, "collect: not the oldest frame in flight "
                                                 "(frames are collected in start order)"));
    return;
  }
  // Read in its slot, which leaves the ring on return; only a start reuses the slot, and
  // nothing here starts a frame.
  Frame& f = frames_.front();
  struct PopOnReturn {
    SlotRing<Frame>& frames;
    ~PopOnReturn() { frames.pop(); }
  } pop_on_return{frames_};
  if (!f.ticket) {
    out = std::move(f.result);
    return;
  }
  out.warning.clear();
  out.device_projection = false;
  if (f.generation != generation_) {
    // Started on a scorer that has since failed and been replaced: rescore on the fallback.
    out.warning = fmt::format("backend {} failed before this frame finished; rescored on {}",
                              to_string(f.started_on), to_string(active_->backend()));
    rescore(f, out);
    return;
  }
  // Into the vectors `out` already has (the host backends swap them with the finished score's).
  if (!out.score) out.score = FrameScore{};
  if (auto ok = active_->collect_into(*f.ticket, *out.score); !ok) out.score = ok.error();
  out.backend = active_->backend();
  out.device = active_->device();
  if (out.score && f.on_device) {
    // The device's image and statistics, for the records' input checks and trouble map.
    const auto* device = dynamic_cast<const VulkanScorer*>(active_.get());
    f.points->projected = true;
    f.points->stats = device->last_projection_stats().value_or(ProjectionStats{});
    if (auto ok = device->last_projected_image(*f.geometry, f.points->image); !ok)
      out.score = ok.error();
    else
      out.device_projection = true;
  }
  if (!out.score && fall_back(out.score.error(), out)) rescore(f, out);
}

Result<FrameScore> FallbackScorer::collect(Ticket ticket) { return collect_frame(ticket).score; }

}  // namespace lidarq
