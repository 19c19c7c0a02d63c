// The calibration library (lidarq/calibration.hpp): thresholds are the right order statistics
// of the nominal scores, too few frames is an error naming how many are needed, percentiles and
// z-scores place a score in the distribution, verdicts follow the documented level rule, a
// calibration survives its config file, and rescoring under another γ_ref equals scoring again.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

#include "lidarq/calibration.hpp"
#include "lidarq/monitor.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

// n distinct scores 0.001 * (1..n), shuffled, so the k-th smallest is 0.001 * k.
std::vector<double> shuffled_scores(int n, unsigned seed) {
  std::vector<double> v;
  for (int i = 1; i <= n; ++i) v.push_back(0.001 * i);
  std::shuffle(v.begin(), v.end(), std::mt19937(seed));
  return v;
}

double fraction_below(const std::vector<double>& v, double t) {
  return static_cast<double>(std::count_if(v.begin(), v.end(), [&](double s) { return s < t; })) /
         static_cast<double>(v.size());
}

TEST(Calibration, ThresholdIsTheOrderStatisticThatFlagsAtMostTheRate) {
  struct Case {
    int n;
    double fpr;
    int kth;  // k + 1: the threshold lies midway between the k-th and (k+1)-th smallest
  };
  // k = floor(fpr * n) nominal frames below it.
  for (const Case c : {Case{20, 0.05, 2}, Case{100, 0.01, 2}, Case{100, 0.05, 6}, Case{23, 0.1, 3},
                       Case{29, 0.05, 2}, Case{1000, 0.01, 11}}) {
    const auto scores = shuffled_scores(c.n, static_cast<unsigned>(c.n));
    auto t = threshold_at_fpr(scores, c.fpr);
    ASSERT_TRUE(t.ok()) << t.error().message;
    EXPECT_NEAR(*t, 0.001 * (c.kth - 0.5), 1e-12) << "n=" << c.n << " fpr=" << c.fpr;
    EXPECT_LE(fraction_below(scores, *t), c.fpr + 1e-12);
    EXPECT_NEAR(fraction_below(scores, *t), (c.kth - 1) / static_cast<double>(c.n), 1e-12);
  }
}

TEST(Calibration, TooFewFramesSaysHowManyAreNeeded) {
  EXPECT_EQ(frames_needed(0.01), 100u);
  EXPECT_EQ(frames_needed(0.05), 20u);
  EXPECT_EQ(frames_needed(0.1), 10u);
  EXPECT_EQ(frames_needed(0.3), 4u);
  auto t = threshold_at_fpr(shuffled_scores(19, 1), 0.05);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.error().message.find("at least 20"), std::string::npos) << t.error().message;
  EXPECT_NE(t.error().message.find("got 19"), std::string::npos) << t.error().message;
  EXPECT_TRUE(threshold_at_fpr(shuffled_scores(20, 1), 0.05).ok());

  auto c = calibrate_scores(shuffled_scores(6, 2), {0.05, 0.01});
  ASSERT_FALSE(c.ok());
  const std::string& m = c.error().message;
  EXPECT_NE(m.find("6 nominal frames"), std::string::npos) << m;
  EXPECT_NE(m.find("0.01 needs at least 100"), std::string::npos) << m;
  EXPECT_NE(m.find("0.05 needs at least 20"), std::string::npos) << m;
  EXPECT_FALSE(calibrate_scores({}, {}).ok());
  EXPECT_FALSE(threshold_at_fpr(shuffled_scores(100, 1), 0.0).ok());
  EXPECT_FALSE(threshold_at_fpr(shuffled_scores(100, 1), 1.0).ok());
}

TEST(Calibration, DistributionMedianMadQuantilesAndThresholds) {
  // 1..9 and an outlier: median 5.5, |x - 5.5| = 0.5,0.5,1.5,1.5,...,4.5 and 94.5 -> MAD 2.5.
  std::vector<double> s = {9, 1, 8, 2, 100, 3, 7, 4, 6, 5};
  auto c = calibrate_scores(s, {0.1, 0.2, 0.1});
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->frames, 10u);
  EXPECT_DOUBLE_EQ(c->median, 5.5);
  EXPECT_DOUBLE_EQ(c->mad, 2.5);
  ASSERT_EQ(c->quantiles.size(), 101u);
  EXPECT_DOUBLE_EQ(c->quantiles.front(), 1);
  EXPECT_DOUBLE_EQ(c->quantiles.back(), 100);
  EXPECT_DOUBLE_EQ(c->quantiles[50], 5.5);
  EXPECT_TRUE(std::is_sorted(c->quantiles.begin(), c->quantiles.end()));
  ASSERT_EQ(c->fpr, (std::vector<double>{0.1, 0.2}));  // sorted, duplicates merged
  EXPECT_EQ(c->thresholds, (std::vector<double>{1.5, 2.5}));
  // Non-finite scores are not nominal frames.
  auto f = calibrate_scores({NAN, 1.0, INFINITY, 2.0}, {});
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->frames, 2u);
}

TEST(Calibration, PercentileAndZScorePlaceAScoreInTheNominalDistribution) {
  std::vector<double> s;
  for (int i = 0; i <= 100; ++i) s.push_back(0.5 + 0.001 * i);  // quantile p is 0.5 + 0.001 p
  auto c = calibrate_scores(s, {0.05});
  ASSERT_TRUE(c.ok());
  EXPECT_NEAR(nominal_percentile(*c, 0.5 + 0.001 * 37), 37.0, 1e-9);
  EXPECT_NEAR(nominal_percentile(*c, 0.5 + 0.001 * 37.5), 37.5, 1e-6);
  EXPECT_EQ(nominal_percentile(*c, 0.1), 0.0);
  EXPECT_EQ(nominal_percentile(*c, 0.9), 100.0);
  EXPECT_NEAR(c->median, 0.55, 1e-12);
  EXPECT_NEAR(c->mad, 0.025, 1e-12);
  EXPECT_NEAR(nominal_z_score(*c, 0.55 - 2 * 1.4826 * 0.025), -2.0, 1e-9);
  Calibration flat = *c;
  flat.mad = 0;
  EXPECT_TRUE(std::isnan(nominal_z_score(flat, 0.5)));
}

TEST(Calibration, VerdictLevelsFollowTheDocumentedRule) {
  auto c = calibrate_scores(shuffled_scores(100, 3), {0.01, 0.05});
  ASSERT_TRUE(c.ok());
  auto made = make_verdict_rule(*c, std::nullopt);
  ASSERT_TRUE(made.ok() && made->has_value());
  const VerdictRule rule = **made;
  EXPECT_DOUBLE_EQ(rule.error_below, 0.0015);  // floor(0.01 * 100) = 1 below: 1st..2nd smallest
  ASSERT_TRUE(rule.warn_below);
  EXPECT_DOUBLE_EQ(*rule.warn_below, 0.0055);  // floor(0.05 * 100) = 5 below: 5th..6th

  const Verdict low = verdict(rule, FrameStatus::ok, 0.0012);
  EXPECT_EQ(low.anomalous, true);
  EXPECT_EQ(low.level, DiagnosticLevel::error);
  EXPECT_DOUBLE_EQ(low.threshold, 0.0015);
  ASSERT_TRUE(low.percentile);
  EXPECT_LT(*low.percentile, 1.0);
  const Verdict warn = verdict(rule, FrameStatus::ok, 0.004);
  EXPECT_EQ(warn.anomalous, false);
  EXPECT_EQ(warn.level, DiagnosticLevel::warn);
  const Verdict fine = verdict(rule, FrameStatus::ok, 0.05);
  EXPECT_EQ(fine.anomalous, false);
  EXPECT_EQ(fine.level, DiagnosticLevel::ok);
  EXPECT_NEAR(*fine.percentile, 49.0 / 99.0 * 100.0, 1e-6);  // 0.05 is the 50th of 100 scores
  EXPECT_EQ(verdict(rule, FrameStatus::ok, 0.0015).level, DiagnosticLevel::warn);  // not below
  const Verdict blocked = verdict(rule, FrameStatus::no_returns, std::nullopt);
  EXPECT_EQ(blocked.level, DiagnosticLevel::stale);
  EXPECT_FALSE(blocked.anomalous);
  EXPECT_FALSE(blocked.percentile);
  const Verdict corrupt = verdict(rule, FrameStatus::non_finite, std::nullopt);
  EXPECT_EQ(corrupt.level, DiagnosticLevel::error);
  EXPECT_EQ(corrupt.anomalous, true);
  EXPECT_EQ(judge_failure(rule).level, DiagnosticLevel::stale);
  EXPECT_FALSE(judge_failure(rule).anomalous);

  // --threshold wins and is the only threshold; the calibration still gives percentiles.
  auto fixed = make_verdict_rule(*c, 0.01);
  ASSERT_TRUE(fixed.ok() && fixed->has_value());
  EXPECT_FALSE((*fixed)->warn_below);
  const Verdict v = verdict(**fixed, FrameStatus::ok, 0.009);
  EXPECT_EQ(v.level, DiagnosticLevel::error);
  EXPECT_TRUE(v.percentile);
  auto alone = make_verdict_rule(std::nullopt, 0.45);
  ASSERT_TRUE(alone.ok() && alone->has_value());
  EXPECT_EQ(verdict(**alone, FrameStatus::ok, 0.44).level, DiagnosticLevel::error);
  EXPECT_EQ(verdict(**alone, FrameStatus::ok, 0.46).level, DiagnosticLevel::ok);
  EXPECT_FALSE(verdict(**alone, FrameStatus::ok, 0.44).percentile);
  auto none = make_verdict_rule(std::nullopt, std::nullopt);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  Calibration no_thresholds = *c;
  no_thresholds.fpr.clear();
  no_thresholds.thresholds.clear();
  EXPECT_FALSE(make_verdict_rule(no_thresholds, std::nullopt)->has_value());
  EXPECT_FALSE(make_verdict_rule(std::nullopt, NAN).ok());
}

TEST(Calibration, MonitorStatesHaveDiagnosticLevelsAndThresholdsFromTheRule) {
  EXPECT_EQ(diagnostic_level(HealthState::nominal), DiagnosticLevel::ok);
  EXPECT_EQ(diagnostic_level(HealthState::degraded), DiagnosticLevel::error);
  EXPECT_EQ(diagnostic_level(HealthState::fault), DiagnosticLevel::error);
  EXPECT_EQ(diagnostic_level(HealthState::no_returns), DiagnosticLevel::stale);
  EXPECT_EQ(diagnostic_level(HealthState::unknown), DiagnosticLevel::stale);
  VerdictRule r;
  r.error_below = 0.4;
  r.warn_below = 0.45;
  HealthThresholds base;
  base.enter_frames = 7;
  const HealthThresholds t = thresholds_of(r, base);
  EXPECT_EQ(t.enter_below, 0.4);
  EXPECT_EQ(t.exit_above, 0.45);
  EXPECT_EQ(t.enter_frames, 7);
  r.warn_below.reset();
  EXPECT_EQ(thresholds_of(r).exit_above, 0.4);
  EXPECT_EQ(to_string(DiagnosticLevel::warn), std::string("WARN"));
}

std::string write_toml(const std::string& name, const std::string& head,
                       const std::vector<std::pair<std::string, std::vector<std::string>>>& e) {
  const std::string path = test::fixture(name);
  std::ofstream f(path);
  f << head;
  for (const auto& [k, v] : e) {
    f << k << " = [";
    for (std::size_t i = 0; i < v.size(); ++i) {
      const bool text = k == "calibration-model" || k == "calibration-serial";
      f << (i ? ", " : "") << (text ? "\"" + v[i] + "\"" : v[i]);
    }
    f << "]\n";
  }
  return path;
}

TEST(Calibration, SurvivesItsConfigFileAndTheSetupIgnoresItsKeys) {
  std::vector<double> s = shuffled_scores(40, 5);
  for (double& x : s) x = 0.5 + x / 3;  // values with no short decimal form
  auto c = calibrate_scores(s, {0.05, 0.1});
  ASSERT_TRUE(c.ok());
  c->model = "hdl32";
  c->serial = "SN 1234";
  const std::string path = write_toml("calibration.toml", "sensor = \"hdl32\"\ngamma-ref = 12\n",
                                      calibration_entries(*c));
  auto file = read_config_file(path);
  ASSERT_TRUE(file.ok()) << file.error().message;
  auto back = read_calibration(*file);
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_TRUE(back->has_value());
  const Calibration& b = **back;
  EXPECT_EQ(b.model, "hdl32");
  EXPECT_EQ(b.serial, "SN 1234");
  EXPECT_EQ(b.frames, 40u);
  EXPECT_EQ(b.median, c->median);  // round-trip precision
  EXPECT_EQ(b.mad, c->mad);
  EXPECT_EQ(b.quantiles, c->quantiles);
  EXPECT_EQ(b.fpr, c->fpr);
  EXPECT_EQ(b.thresholds, c->thresholds);

  SetupRequest request;
  request.config_file = path;
  auto setup = make_frame_setup(request);
  ASSERT_TRUE(setup.ok()) << setup.error().message;
  EXPECT_EQ(setup->sensor, "hdl32");

  auto plain = read_config_file(write_toml("plain.toml", "sensor = \"hdl32\"\n", {}));
  ASSERT_TRUE(plain.ok());
  auto nothing = read_calibration(*plain);
  ASSERT_TRUE(nothing.ok());
  EXPECT_FALSE(nothing->has_value());

  auto entries = calibration_entries(*c);
  std::erase_if(entries, [](const auto& e) { return e.first == "calibration-median"; });
  auto broken = read_calibration(*read_config_file(write_toml("broken.toml", "", entries)));
  ASSERT_FALSE(broken.ok());
  EXPECT_NE(broken.error().message.find("broken.toml"), std::string::npos) << broken.error().message;
  EXPECT_NE(broken.error().message.find("calibration-median"), std::string::npos);
  entries = calibration_entries(*c);
  for (auto& [k, v] : entries)
    if (k == "calibration-thresholds") v.pop_back();
  auto uneven = read_calibration(*read_config_file(write_toml("uneven.toml", "", entries)));
  ASSERT_FALSE(uneven.ok());
  EXPECT_NE(uneven.error().message.find("differ in length"), std::string::npos) << uneven.error().message;
}

TEST(Calibration, RescoreEqualsScoringAgainWithThatGammaRef) {
  auto scorer = make_reference_scorer();
  const RangeImage image = test::random_image(16, 96, 11, 7);
  MetricConfig off = test::cells_of(4, 16);
  auto base = scorer->score(image, off);
  ASSERT_TRUE(base.ok());
  for (double gamma : {0.2, 0.5, 0.9}) {
    MetricConfig on = off;
    on.gamma_ref = gamma;
    auto again = scorer->score(image, on);
    ASSERT_TRUE(again.ok() && again->score);
    const auto re = rescore(*base, on);
    ASSERT_TRUE(re);
    EXPECT_NEAR(*re, *again->score, 1e-12) << "gamma_ref " << gamma;
  }
}

}  // namespace
}  // namespace lidarq
