#include <fmt/format.h>

#include "cpu/cpu_scorer.hpp"
#include "lidarq/devices.hpp"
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

Status Scorer::score_into(const RangeImage& image, const MetricConfig& config, FrameScore& out) {
  auto s = score(image, config);
  if (!s) return s.error();
  out = std::move(s).value();
  return {};
}

Status Scorer::collect_into(Ticket ticket, FrameScore& out) {
  auto s = collect(ticket);
  if (!s) return s.error();
  out = std::move(s).value();
  return {};
}

bool is_device_error(Errc code) {
  return code == Errc::no_device || code == Errc::vulkan || code == Errc::device_lost ||
         code == Errc::out_of_memory;
}

Result<std::unique_ptr<Scorer>> make_scorer(Backend backend, const ScorerOptions& options) {
  switch (backend) {
    case Backend::automatic:
      return make_scorer(resolve_backend(backend, device_selector(options.device)).backend,
                         options);
    case Backend::reference: return make_reference_scorer();
    case Backend::cpu: return make_cpu_scorer(options.cpu_threads);
    case Backend::vulkan: return make_vulkan_scorer(options);
  }
  return fail(Errc::internal, "make_scorer: not a backend");
}

Result<std::unique_ptr<Scorer>> make_scorer(std::string_view backend,
                                            const ScorerOptions& options) {
  auto parsed = parse_backend(backend);
  if (!parsed) return parsed.error();
  return make_scorer(*parsed, options);
}

}  // namespace lidarq
