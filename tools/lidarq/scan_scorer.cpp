#include "scan_scorer.hpp"

#include <iostream>

namespace lidarq::cli {

Status FallbackScorer::fall_back(const Error& why) {
  std::cerr << "lidarq: warning: " << why.message << " (" << errc_name(why.code)
            << "); scoring the rest of the run on the cpu backend\n";
  auto made = make_scorer("cpu");
  if (!made) return made.error();
  scorer_ = std::move(made).value();
  fell_back_ = true;
  return {};
}

Result<FallbackScorer> FallbackScorer::make(const std::string& backend,
                                            const ScorerOptions& options) {
  FallbackScorer s;
  auto made = make_scorer(backend, options);
  if (made) {
    s.scorer_ = std::move(made).value();
    return s;
  }
  if (backend == "cpu" || !is_device_error(made.error().code)) return made.error();
  LIDARQ_TRY(s.fall_back(made.error()));
  return s;
}

Result<FrameScore> FallbackScorer::score(const RangeImage& image, const MetricConfig& config) {
  auto scored = scorer_->score(image, config);
  if (scored || fell_back_ || scorer_->backend() == "cpu" || !is_device_error(scored.error().code))
    return scored;
  LIDARQ_TRY(fall_back(scored.error()));
  return scorer_->score(image, config);
}

}  // namespace lidarq::cli
