// The metric's rules on hand-computed cases, through the reference scorer.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "lidarq/metric.hpp"
#include "lidarq/scorer.hpp"

namespace lidarq {
namespace {

// An image whose pixels are 1 degree apart both ways, so weights are 1/(drow^2 + dcol^2).
ImageGeometry unit_geometry(int rows, int cols) {
  ImageGeometry g;
  g.rows = rows;
  g.cols = cols;
  g.el_max_deg = rows / 2.0;
  g.el_min_deg = -rows / 2.0;
  g.az_min_deg = 0;
  g.az_max_deg = cols;
  return g;
}

RangeImage image_of(int rows, int cols, const std::vector<float>& range, float intensity = 10) {
  RangeImage im = RangeImage::empty(unit_geometry(rows, cols));
  im.range = range;
  im.intensity.assign(range.size(), intensity);
  return im;
}

MetricConfig whole_image(int rows, int cols) {
  MetricConfig c;
  c.cell_rows = rows;
  c.cell_cols = cols;
  return c;
}

FrameScore score(const RangeImage& im, const MetricConfig& c) {
  auto s = make_reference_scorer()->score(im, c);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().message);
  return s.ok() ? s.value() : FrameScore{};
}

TEST(Metric, HandComputedThreePixelRow) {
  // r = 1, 2, 4: z = -4/3, -1/3, 5/3; w01 = w12 = 1, w02 = 1/4.
  // numerator = 2(4/9 - 5/9 - 5/9) = -4/3, W = 4.5, denominator = 14/3:
  // I = (3 / 4.5) (-4/3) / (14/3) = -4/21.
  FrameScore f = score(image_of(1, 3, {1, 2, 4}), whole_image(1, 3));
  ASSERT_EQ(f.n.size(), 1u);
  EXPECT_EQ(f.n[0], 3);
  EXPECT_NEAR(f.moran[0], -4.0 / 21.0, 1e-12);
  EXPECT_NEAR(*f.score, -4.0 / 21.0, 1e-12);
}

TEST(Metric, HandComputedTwoByTwo) {
  // r = [1 2; 2 1] on a 1-degree grid: neighbours across an edge have w = 1, diagonals 1/2.
  // z = -1/2, 1/2, 1/2, -1/2. Edge pairs (4 unordered) have z_i z_j = -1/4, diagonal pairs
  // (2) have +1/4. numerator = 2(4 * -1/4 + 2 * 1/2 * 1/4) = -3/2, W = 2(4 + 1) = 10,
  // denominator = 1: I = (4/10)(-3/2) = -3/5.
  FrameScore f = score(image_of(2, 2, {1, 2, 2, 1}), whole_image(2, 2));
  EXPECT_NEAR(f.moran[0], -0.6, 1e-12);
}

TEST(Metric, UniformWeightsGiveMinusOneOverNMinusOne) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> range(1.0f, 80.0f);
  std::bernoulli_distribution valid(0.6);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<float> r(8 * 8);
    for (float& x : r) x = valid(rng) ? range(rng) : 0.0f;
    MetricConfig c = whole_image(8, 8);
    c.weights = Weights::uniform;
    FrameScore f = score(image_of(8, 8, r), c);
    SCOPED_TRACE("trial " + std::to_string(trial) + " n=" + std::to_string(f.n[0]));
    if (f.n[0] >= 3) EXPECT_NEAR(f.moran[0], -1.0 / (f.n[0] - 1), 1e-12);
  }
}

TEST(Metric, SpecialCasesByCount) {
  // Four 1x2 cells: empty, one point, two different points, two equal points.
  FrameScore f = score(image_of(1, 8, {0, 0, 5, 0, 3, 7, 4, 4}), whole_image(1, 2));
  EXPECT_EQ(f.n, (std::vector<int32_t>{0, 1, 2, 2}));
  EXPECT_TRUE(std::isnan(f.moran[0]));
  EXPECT_TRUE(std::isnan(f.mean_intensity[0]));
  EXPECT_EQ(f.moran[1], -1.0);
  EXPECT_EQ(f.moran[2], -1.0);
  EXPECT_EQ(f.moran[3], -1.0);
  EXPECT_EQ(f.cells_occupied, 3);
  EXPECT_DOUBLE_EQ(*f.score, -1.0);  // the empty cell does not enter the mean
}

TEST(Metric, AllEqualIsPlusOneAndExact) {
  FrameScore f = score(image_of(1, 3, {7, 7, 7}), whole_image(1, 3));
  EXPECT_EQ(f.moran[0], 1.0);
  // The next float above 7 makes the cell non-constant: the formula applies, not +1.
  FrameScore g = score(image_of(1, 3, {7, 7, std::nextafter(7.0f, 8.0f)}), whole_image(1, 3));
  EXPECT_LT(g.moran[0], 1.0);
}

TEST(Metric, CheckerboardIsNegativeRampIsPositive) {
  std::vector<float> checker(8 * 8), ramp(8 * 8);
  for (int u = 0; u < 8; ++u)
    for (int v = 0; v < 8; ++v) {
      checker[u * 8 + v] = (u + v) % 2 ? 10.0f : 20.0f;
      ramp[u * 8 + v] = 10.0f + u + v;
    }
  // Long-range weights dilute the alternation: -0.217 for this 8x8 board.
  EXPECT_LT(score(image_of(8, 8, checker), whole_image(8, 8)).moran[0], -0.2);
  EXPECT_GT(score(image_of(8, 8, ramp), whole_image(8, 8)).moran[0], 0.5);
}

TEST(Metric, IntensityMultiplier) {
  MetricConfig c;
  EXPECT_EQ(intensity_multiplier(0.0, c), 1.0);  // off without gamma_ref
  c.gamma_ref = 10.0;
  c.k = 1.0;
  EXPECT_NEAR(intensity_multiplier(5.0, c), std::exp(0.5), 1e-12);
  EXPECT_EQ(intensity_multiplier(10.0, c), 1.0);
  EXPECT_EQ(intensity_multiplier(50.0, c), 1.0);  // high intensity is ignored
  EXPECT_NEAR(intensity_multiplier(0.0, c), std::exp(1.0), 1e-12);
  c.k = 2.0;
  EXPECT_NEAR(intensity_multiplier(2.5, c), std::exp(1.5), 1e-12);
  c.k = 0.0;
  EXPECT_EQ(intensity_multiplier(0.0, c), 1.0);
  c.k = 1.0;
  EXPECT_NEAR(intensity_multiplier(-50.0, c), std::exp(1.0), 1e-12);  // deficit capped at 1
}

TEST(Metric, MultiplierScalesTheScore) {
  MetricConfig c = whole_image(1, 3);
  c.gamma_ref = 20.0;
  c.k = 1.0;
  FrameScore f = score(image_of(1, 3, {1, 2, 4}, 5.0f), c);
  EXPECT_NEAR(f.mean_intensity[0], 5.0, 1e-12);
  EXPECT_NEAR(f.multiplier[0], std::exp(0.75), 1e-12);
  EXPECT_NEAR(*f.score, std::exp(0.75) * -4.0 / 21.0, 1e-12);
}

TEST(Metric, EmptyCellPolicies) {
  // Cells: {7,7,7} -> +1, {1,2,4} -> -4/21, {0,0,0} empty, {5,0,0} -> -1.
  RangeImage im = image_of(1, 12, {7, 7, 7, 1, 2, 4, 0, 0, 0, 5, 0, 0});
  MetricConfig c = whole_image(1, 3);
  FrameScore skip = score(im, c);
  EXPECT_EQ(skip.cells_occupied, 3);
  EXPECT_NEAR(*skip.score, (1.0 - 4.0 / 21.0 - 1.0) / 3.0, 1e-12);
  c.empty_cells = EmptyCells::zero;
  FrameScore zero = score(im, c);
  EXPECT_NEAR(*zero.score, (1.0 - 4.0 / 21.0 - 1.0) / 4.0, 1e-12);
}

TEST(Metric, NoReturnsHasNoScore) {
  FrameScore f = score(image_of(2, 4, std::vector<float>(8, 0.0f)), whole_image(2, 2));
  EXPECT_EQ(f.status, FrameStatus::no_returns);
  EXPECT_FALSE(f.score.has_value());
  EXPECT_EQ(f.cells_occupied, 0);
}

TEST(Metric, NonFiniteIntensityIsReportedNotAveraged) {
  RangeImage im = image_of(1, 6, {1, 2, 4, 1, 2, 4});
  im.intensity[4] = std::nanf("");
  MetricConfig c = whole_image(1, 3);
  c.gamma_ref = 10;
  FrameScore f = score(im, c);
  EXPECT_EQ(f.status, FrameStatus::non_finite);
  EXPECT_FALSE(f.score.has_value());
}

TEST(Metric, NanRangeIsNoReturn) {
  FrameScore f = score(image_of(1, 3, {1, std::nanf(""), 4}), whole_image(1, 3));
  EXPECT_EQ(f.n[0], 2);
}

TEST(Metric, ValidationMessages) {
  ImageGeometry g;  // the default 64 x 2048 HDL-64E grid
  MetricConfig c;
  EXPECT_TRUE(validate(c, g).ok());
  c.cell_rows = 7;
  auto s = validate(c, g);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("does not divide"), std::string::npos);
  c = MetricConfig{};
  c.gamma_ref = 0.0;
  EXPECT_FALSE(validate(c, g).ok());
  c = MetricConfig{};
  c.k = -1.0;
  EXPECT_FALSE(validate(c, g).ok());
  ImageGeometry bad = g;
  bad.el_min_deg = bad.el_max_deg;
  EXPECT_FALSE(validate(c, bad).ok());
  bad = g;
  bad.row_elevation_deg.assign(64, 1.0);
  EXPECT_FALSE(validate(bad).ok());  // not strictly decreasing
}

TEST(Metric, ElevationTableChangesTheWeights) {
  // The same 2x2 values; with rows 10 degrees apart the vertical pairs weigh almost nothing,
  // so I is decided by the horizontal (opposite-valued) pairs alone: -1.
  RangeImage im = image_of(2, 2, {1, 2, 2, 1});
  im.geometry.row_elevation_deg = {5.0, -5.0};
  im.geometry.el_max_deg = 6;
  im.geometry.el_min_deg = -6;
  FrameScore f = score(im, whole_image(2, 2));
  EXPECT_LT(f.moran[0], -0.95);
}

}  // namespace
}  // namespace lidarq
