// The intensity modes: the formulas on hand cases (paper K*I; directional K*I below zero and
// I/K from zero up), their names, and every backend against the reference with each mode on
// random images whose cells span dim and bright, clustered and scattered.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "lidarq/metric.hpp"
#include "lidarq/scorer.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

TEST(IntensityMode, PaperMultipliesEverySign) {
  EXPECT_DOUBLE_EQ(combine(0.5, 2.0, IntensityMode::paper), 1.0);
  EXPECT_DOUBLE_EQ(combine(-0.5, 2.0, IntensityMode::paper), -1.0);
  EXPECT_DOUBLE_EQ(combine(0.0, 2.0, IntensityMode::paper), 0.0);
  EXPECT_DOUBLE_EQ(combine(0.7, 1.0, IntensityMode::paper), 0.7);
}

TEST(IntensityMode, DirectionalDividesClusteredAndMultipliesScatteredCells) {
  EXPECT_DOUBLE_EQ(combine(0.5, 2.0, IntensityMode::directional), 0.25);
  EXPECT_DOUBLE_EQ(combine(-0.5, 2.0, IntensityMode::directional), -1.0);
  EXPECT_DOUBLE_EQ(combine(1.0, std::exp(1.0), IntensityMode::directional), std::exp(-1.0));
  // K = 1 (no deficit, or no gamma_ref): both modes are plain I.
  for (double i : {-1.0, -0.3, 0.0, 0.4, 1.0})
    EXPECT_DOUBLE_EQ(combine(i, 1.0, IntensityMode::directional), i) << "I = " << i;
}

TEST(IntensityMode, DirectionalIsContinuousAtZeroAndNeverRewardsADimCell) {
  const double eps = 1e-12;
  EXPECT_NEAR(combine(eps, 3.0, IntensityMode::directional),
              combine(-eps, 3.0, IntensityMode::directional), 1e-11);
  // For every I, a larger K (a darker cell) gives a contribution no higher than a smaller one;
  // the paper's K*I breaks this for every I > 0.
  for (double i = -1.0; i <= 1.0; i += 0.125) {
    for (double k = 1.0; k < 3.0; k += 0.25) {
      EXPECT_LE(combine(i, k + 0.25, IntensityMode::directional),
                combine(i, k, IntensityMode::directional))
          << "I = " << i << ", K = " << k;
    }
  }
  EXPECT_GT(combine(0.5, 2.0, IntensityMode::paper), combine(0.5, 1.0, IntensityMode::paper));
}

TEST(IntensityMode, NaNStaysNaN) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(std::isnan(combine(nan, 2.0, IntensityMode::directional)));
  EXPECT_TRUE(std::isnan(combine(0.5, nan, IntensityMode::directional)));
}

TEST(IntensityMode, NamesRoundTrip) {
  for (IntensityMode m : {IntensityMode::paper, IntensityMode::directional})
    EXPECT_EQ(parse_intensity_mode(to_string(m)), m);
  EXPECT_EQ(parse_intensity_mode("Directional"), std::nullopt);
  EXPECT_EQ(parse_intensity_mode(""), std::nullopt);
}

// A 32 x 256 image with 4 x 32 cells: each cell is smooth (I near +1) or scattered (I near 0 or
// below), dim or bright, some sparse, so both branches of both modes are exercised.
RangeImage random_image(uint32_t seed) {
  ImageGeometry g;
  g.rows = 32;
  g.cols = 256;
  g.el_max_deg = 3;
  g.el_min_deg = -25;
  RangeImage im = RangeImage::empty(g);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int cu = 0; cu < 8; ++cu)
    for (int cv = 0; cv < 8; ++cv) {
      const bool smooth = u(rng) < 0.5f;
      const float brightness = u(rng);  // the cell's intensity level, 0..1 (gamma_ref 0.5)
      const float drop = u(rng) < 0.2f ? 0.9f : 0.05f;
      const float base = 5.0f + 40.0f * u(rng);
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 32; ++c) {
          if (u(rng) < drop) continue;
          const std::size_t p = static_cast<std::size_t>(cu * 4 + r) * g.cols + cv * 32 + c;
          im.range[p] = smooth ? base + 0.05f * c + 0.2f * r + 0.02f * u(rng) : 1.0f + 60.0f * u(rng);
          im.intensity[p] = brightness * (0.8f + 0.4f * u(rng));
        }
    }
  return im;
}

class ModeVsReference : public ::testing::TestWithParam<Backend> {};

TEST_P(ModeVsReference, EveryModeMatchesTheReference) {
  auto log = std::make_shared<ValidationLog>();
  {
    auto fast = test::make_checked_scorer(GetParam(), log);
    ASSERT_TRUE(fast) << to_string(GetParam());
    auto reference = make_reference_scorer();
    for (IntensityMode mode : {IntensityMode::paper, IntensityMode::directional}) {
      for (uint32_t seed = 1; seed <= 3; ++seed) {
        MetricConfig c;
        c.cell_rows = 4;
        c.cell_cols = 32;
        c.gamma_ref = 0.5;
        c.k = 2.0;
        c.intensity = mode;
        const RangeImage im = random_image(seed);
        auto want = reference->score(im, c);
        auto got = fast->score(im, c);
        ASSERT_TRUE(want && got) << to_string(GetParam()) << " " << to_string(mode) << " seed " << seed;
        ASSERT_TRUE(want->score && got->score);
        EXPECT_NEAR(*got->score, *want->score, 1e-4)
            << to_string(GetParam()) << ", mode " << to_string(mode) << ", seed " << seed;
        int positive = 0, dim = 0;
        for (std::size_t i = 0; i < want->moran.size(); ++i) {
          if (want->n[i] == 0) continue;
          EXPECT_NEAR(got->moran[i], want->moran[i], 1e-4) << "cell " << i;
          EXPECT_NEAR(got->multiplier[i], want->multiplier[i], 1e-4) << "cell " << i;
          positive += want->moran[i] > 0;
          dim += want->multiplier[i] > 1.01;
        }
        // The case is only a test of both branches if it has clustered and dim cells.
        EXPECT_GT(positive, 5);
        EXPECT_GT(dim, 5);
      }
    }
    // The two modes must differ on these images, or the comparison above proves nothing.
    MetricConfig paper, directional;
    paper.cell_rows = directional.cell_rows = 4;
    paper.cell_cols = directional.cell_cols = 32;
    paper.gamma_ref = directional.gamma_ref = 0.5;
    paper.k = directional.k = 2.0;
    paper.intensity = IntensityMode::paper;
    directional.intensity = IntensityMode::directional;
    auto a = fast->score(random_image(1), paper);
    auto b = fast->score(random_image(1), directional);
    ASSERT_TRUE(a && b && a->score && b->score);
    EXPECT_GT(*a->score - *b->score, 0.05);
  }
  test::expect_no_validation_messages(*log);
}

INSTANTIATE_TEST_SUITE_P(Backends, ModeVsReference, ::testing::Values(Backend::cpu, Backend::vulkan));

}  // namespace
}  // namespace lidarq
