// Nominal score distributions, thresholds at false-alarm rates, and verdicts against them.

#include "lidarq/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "lidarq/quote_bytes.hpp"

namespace lidarq {

namespace {

// fpr * n can land a hair below an integer (0.05 * 20 in binary); counts are whole frames.
constexpr double kCountSlack = 1e-9;

Status check_fpr(double fpr) {
  if (!(fpr > 0.0 && fpr < 1.0))
    return fail(Errc::invalid_argument,
                fmt::format("false-alarm rate {} is not between 0 and 1 (0.01 is 1 %)", fpr));
  return {};
}

}  // namespace

double percentile_of_sorted(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return NAN;
  const double pos = p / 100.0 * static_cast<double>(sorted.size() - 1);
  const auto i = static_cast<std::size_t>(std::floor(pos));
  const std::size_t j = std::min(i + 1, sorted.size() - 1);
  return sorted[i] + (pos - static_cast<double>(i)) * (sorted[j] - sorted[i]);
}

std::size_t frames_needed(double fpr) {
  return static_cast<std::size_t>(std::ceil(1.0 / fpr - kCountSlack));
}

Result<double> threshold_at_fpr(std::vector<double> scores, double fpr) {
  LIDARQ_TRY(check_fpr(fpr));
  if (scores.size() < frames_needed(fpr))
    return fail(Errc::invalid_argument,
                fmt::format("a threshold at false-alarm rate {} needs at least {} nominal frames "
                            "(one in {} must score below it); got {}",
                            fpr, frames_needed(fpr), frames_needed(fpr), scores.size()));
  std::sort(scores.begin(), scores.end());
  const auto k = static_cast<std::size_t>(std::floor(fpr * static_cast<double>(scores.size()) + kCountSlack));
  return (scores[k - 1] + scores[k]) / 2;
}

Result<Calibration> calibrate_scores(std::vector<double> scores, std::vector<double> fprs) {
  std::erase_if(scores, [](double s) { return !std::isfinite(s); });
  if (scores.empty()) return fail(Errc::invalid_argument, "no nominal frame has a score");
  std::sort(fprs.begin(), fprs.end());
  fprs.erase(std::unique(fprs.begin(), fprs.end()), fprs.end());
  std::vector<std::string> short_of;
  for (double f : fprs) {
    LIDARQ_TRY(check_fpr(f));
    if (scores.size() < frames_needed(f))
      short_of.push_back(fmt::format("rate {} needs at least {}", f, frames_needed(f)));
  }
  if (!short_of.empty())
    return fail(Errc::invalid_argument,
                fmt::format("{} nominal frames are too few for the thresholds asked: false-alarm "
                            "{} (one in 1/rate frames must score below a threshold)",
                            scores.size(), fmt::join(short_of, ", ")));
  std::sort(scores.begin(), scores.end());
  Calibration c;
  c.frames = scores.size();
  c.median = percentile_of_sorted(scores, 50);
  std::vector<double> dev;
  dev.reserve(scores.size());
  for (double s : scores) dev.push_back(std::abs(s - c.median));
  std::sort(dev.begin(), dev.end());
  c.mad = percentile_of_sorted(dev, 50);
  for (int p = 0; p <= 100; ++p) c.quantiles.push_back(percentile_of_sorted(scores, p));
  c.fpr = fprs;
  for (double f : fprs) {
    auto t = threshold_at_fpr(scores, f);
    if (!t) return t.error();
    c.thresholds.push_back(*t);
  }
  return c;
}

double nominal_percentile(const Calibration& c, double score) {
  const auto& q = c.quantiles;
  if (q.empty() || !std::isfinite(score)) return NAN;
  if (score < q.front()) return 0.0;
  if (score >= q.back()) return 100.0;
  // q[i] <= score < q[j]: interpolate p between i and j (a run of equal quantiles is a step).
  const auto j = static_cast<std::size_t>(std::upper_bound(q.begin(), q.end(), score) - q.begin());
  const std::size_t i = j - 1;
  const double step = 100.0 / static_cast<double>(q.size() - 1);
  return step * (static_cast<double>(i) + (score - q[i]) / (q[j] - q[i]));
}

double nominal_z_score(const Calibration& c, double score) {
  // 1.4826 MAD estimates the standard deviation of a normal sample, robust to a few outliers.
  const double sigma = 1.4826 * c.mad;
  return sigma > 0 ? (score - c.median) / sigma : NAN;
}

std::optional<double> rescore(FrameScore frame, const MetricConfig& config) {
  for (std::size_t i = 0; i < frame.n.size(); ++i)
    if (frame.n[i] > 0) frame.multiplier[i] = intensity_multiplier(frame.mean_intensity[i], config);
  finish_frame(frame, config);
  return frame.score;
}

const char* to_string(DiagnosticLevel level) {
  switch (level) {
    case DiagnosticLevel::ok: return "OK";
    case DiagnosticLevel::warn: return "WARN";
    case DiagnosticLevel::error: return "ERROR";
    case DiagnosticLevel::stale: return "STALE";
  }
  return "?";
}

Result<std::optional<VerdictRule>> make_verdict_rule(const std::optional<Calibration>& calibration,
                                                     std::optional<double> threshold) {
  if (threshold && !std::isfinite(*threshold))
    return fail(Errc::invalid_argument, fmt::format("threshold {} is not a finite number", *threshold));
  if (!calibration && !threshold) return std::optional<VerdictRule>{};
  VerdictRule r;
  r.calibration = calibration;
  if (threshold) {
    r.error_below = *threshold;
  } else {
    // Calibrated with --fpr none: γ_ref and the distribution only, nothing to judge by.
    if (calibration->thresholds.empty()) return std::optional<VerdictRule>{};
    r.error_below = calibration->thresholds.front();
    if (calibration->thresholds.size() > 1 && calibration->thresholds.back() > r.error_below)
      r.warn_below = calibration->thresholds.back();
  }
  return std::optional<VerdictRule>(std::move(r));
}

Verdict verdict(const VerdictRule& rule, FrameStatus status, std::optional<double> score) {
  Verdict v;
  v.threshold = rule.error_below;
  v.warn_threshold = rule.warn_below;
  if (status == FrameStatus::no_returns) {
    v.level = DiagnosticLevel::stale;
    return v;
  }
  if (status == FrameStatus::non_finite || !score || !std::isfinite(*score)) {
    v.anomalous = true;
    v.level = DiagnosticLevel::error;
    return v;
  }
  const double s = *score;
  v.anomalous = s < rule.error_below;
  v.level = *v.anomalous                               ? DiagnosticLevel::error
            : rule.warn_below && s < *rule.warn_below ? DiagnosticLevel::warn
                                                       : DiagnosticLevel::ok;
  if (rule.calibration) {
    v.percentile = nominal_percentile(*rule.calibration, s);
    const double z = nominal_z_score(*rule.calibration, s);
    if (std::isfinite(z)) v.z_score = z;
  }
  return v;
}

Verdict judge_failure(const VerdictRule& rule) {
  Verdict v;
  v.threshold = rule.error_below;
  v.warn_threshold = rule.warn_below;
  v.level = DiagnosticLevel::stale;
  return v;
}

// Config keys ----------------------------------------------------------------------------------

namespace {

constexpr const char* kModel = "calibration-model";
constexpr const char* kSerial = "calibration-serial";
constexpr const char* kFrames = "calibration-frames";
constexpr const char* kMedian = "calibration-median";
constexpr const char* kMad = "calibration-mad";
constexpr const char* kQuantiles = "calibration-quantiles";
constexpr const char* kFpr = "calibration-fpr";
constexpr const char* kThresholds = "calibration-thresholds";

std::string number_text(double v) { return fmt::format("{}", v); }  // shortest round trip

std::vector<std::string> number_texts(const std::vector<double>& v) {
  std::vector<std::string> out;
  for (double x : v) out.push_back(number_text(x));
  return out;
}

Result<double> parse_number(const std::string& path, const char* key, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v))
    return fail(Errc::parse, fmt::format("{}: {}: '{}' is not a number", path, key, text));
  return v;
}

}  // namespace

bool is_calibration_key(const std::string& key) {
  for (const char* k : {kModel, kSerial, kFrames, kMedian, kMad, kQuantiles, kFpr, kThresholds})
    if (key == k) return true;
  return false;
}

std::vector<std::pair<std::string, std::vector<std::string>>> calibration_entries(const Calibration& c) {
  std::vector<std::pair<std::string, std::vector<std::string>>> e;
  e.push_back({kModel, {c.model}});
  if (!c.serial.empty()) e.push_back({kSerial, {c.serial}});
  e.push_back({kFrames, {std::to_string(c.frames)}});
  e.push_back({kMedian, {number_text(c.median)}});
  e.push_back({kMad, {number_text(c.mad)}});
  e.push_back({kQuantiles, number_texts(c.quantiles)});
  e.push_back({kFpr, number_texts(c.fpr)});
  e.push_back({kThresholds, number_texts(c.thresholds)});
  return e;
}

Result<std::optional<Calibration>> read_calibration(const ConfigFile& file) {
  std::map<std::string, std::vector<std::string>> found;
  for (const auto& [key, values] : file.entries)
    if (is_calibration_key(key)) found[key] = values;
  if (found.empty()) return std::optional<Calibration>{};
  const std::string path = quote_bytes(file.path);
  for (const char* k : {kModel, kFrames, kMedian, kMad, kQuantiles})
    if (!found.count(k))
      return fail(Errc::parse, fmt::format("{}: the calibration has no '{}' (rewrite it with "
                                           "lidarq calibrate --out)", path, k));
  auto scalar = [&](const char* key) -> Result<std::string> {
    const auto& v = found[key];
    if (v.size() != 1) return fail(Errc::parse, fmt::format("{}: {}: one value, not a list", path, key));
    return v[0];
  };
  auto numbers = [&](const char* key) -> Result<std::vector<double>> {
    std::vector<double> out;
    for (const auto& t : found[key]) {
      auto v = parse_number(path, key, t);
      if (!v) return v.error();
      out.push_back(*v);
    }
    return out;
  };
  Calibration c;
  auto model = scalar(kModel);
  if (!model) return model.error();
  c.model = *model;
  if (found.count(kSerial)) {
    auto serial = scalar(kSerial);
    if (!serial) return serial.error();
    c.serial = *serial;
  }
  auto frames = scalar(kFrames);
  if (!frames) return frames.error();
  auto n = parse_number(path, kFrames, *frames);
  if (!n) return n.error();
  if (*n < 1 || *n != std::floor(*n))
    return fail(Errc::parse, fmt::format("{}: {}: not a count of frames", path, kFrames));
  c.frames = static_cast<std::size_t>(*n);
  for (auto [key, out] : {std::pair{kMedian, &c.median}, std::pair{kMad, &c.mad}}) {
    auto text = scalar(key);
    if (!text) return text.error();
    auto v = parse_number(path, key, *text);
    if (!v) return v.error();
    *out = *v;
  }
  auto q = numbers(kQuantiles);
  if (!q) return q.error();
  c.quantiles = std::move(q).value();
  if (c.quantiles.size() < 2 || !std::is_sorted(c.quantiles.begin(), c.quantiles.end()))
    return fail(Errc::parse, fmt::format("{}: {}: not an ascending list of percentiles", path, kQuantiles));
  auto fpr = numbers(kFpr);
  if (!fpr) return fpr.error();
  auto thresholds = numbers(kThresholds);
  if (!thresholds) return thresholds.error();
  c.fpr = std::move(fpr).value();
  c.thresholds = std::move(thresholds).value();
  if (c.fpr.size() != c.thresholds.size())
    return fail(Errc::parse, fmt::format("{}: {} and {} differ in length", path, kFpr, kThresholds));
  for (double f : c.fpr)
    if (auto ok = check_fpr(f); !ok) return fail(Errc::parse, fmt::format("{}: {}: {}", path, kFpr, ok.error().message));
  if (!std::is_sorted(c.fpr.begin(), c.fpr.end()) ||
      !std::is_sorted(c.thresholds.begin(), c.thresholds.end()))
    return fail(Errc::parse, fmt::format("{}: {} and {} must be ascending", path, kFpr, kThresholds));
  return std::optional<Calibration>(std::move(c));
}

}  // namespace lidarq
