// The cpu backend against the reference scorer: random images of awkward sizes and every cell
// class the cpu scorer treats differently (empty, n <= 2, constant, sparse enough for direct
// pairs, nearly full, in between), both weightings, both empty-cell policies, with and without
// an elevation table and the intensity multiplier, several frames through one scorer, and
// real frames.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "lidarq/io.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/scorer.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

constexpr double kMoranTolerance = 1e-4;
constexpr double kScoreTolerance = 1e-5;

enum class Pattern {
  smooth,     // a slowly varying surface plus sensor noise: clustered, I near +1
  scattered,  // independent uniform ranges: I near 0
  quantized,  // a few distinct ranges: ties and constant cells
};
const char* to_string(Pattern p) {
  switch (p) {
    case Pattern::smooth: return "smooth";
    case Pattern::scattered: return "scattered";
    case Pattern::quantized: return "quantized";
  }
  return "?";
}

// How pixels lose their return. A negative drop probability asks for a different one per
// cell, drawn from kMixedDrops, so that one image holds every cell class.
constexpr double kMixed = -1.0;
constexpr double kMixedDrops[] = {0.0, 0.0, 0.01, 0.05, 0.3, 0.6, 0.85, 0.95, 0.99, 1.0};

struct Case {
  int cell_rows = 8, cell_cols = 64;
  int grid_rows = 3, grid_cols = 5;  // cells
  double drop = 0.0;                 // probability that a pixel has no return, or kMixed
  Pattern pattern = Pattern::smooth;
  bool elevation_table = false;
  Weights weights = Weights::inverse_square;
  bool gamma_ref = false;
  EmptyCells empty_cells = EmptyCells::skip;
  double constant_cells = 0.1;  // share of cells set to one range
  uint32_t seed = 1;

  std::string describe() const {
    return "cell " + std::to_string(cell_rows) + "x" + std::to_string(cell_cols) + ", grid " +
           std::to_string(grid_rows) + "x" + std::to_string(grid_cols) + " cells, drop " +
           (drop < 0 ? std::string("mixed") : std::to_string(drop)) + ", pattern " +
           to_string(pattern) + ", elevation table " + (elevation_table ? "on" : "off") +
           ", weights " + lidarq::to_string(weights) + ", gamma_ref " +
           (gamma_ref ? "on" : "off") + ", empty cells " + lidarq::to_string(empty_cells) +
           ", constant cells " + std::to_string(constant_cells) + ", seed " + std::to_string(seed);
  }
  MetricConfig config() const {
    MetricConfig c;
    c.cell_rows = cell_rows;
    c.cell_cols = cell_cols;
    c.weights = weights;
    if (gamma_ref) c.gamma_ref = 0.5;
    c.k = 2.0;
    c.empty_cells = empty_cells;
    return c;
  }
};

// A case of a x b cells on a grid of rows x cols cells, the rest default.
Case grid_of(int a, int b, int rows, int cols, double drop) {
  Case k;
  k.cell_rows = a;
  k.cell_cols = b;
  k.grid_rows = rows;
  k.grid_cols = cols;
  k.drop = drop;
  return k;
}

// A geometry of `rows` x `cols` over a 28-degree band and the full circle; with a table, rows
// are unevenly spaced as on a real HDL-64.
ImageGeometry make_geometry(int rows, int cols, bool table, std::mt19937& rng) {
  ImageGeometry g;
  g.rows = rows;
  g.cols = cols;
  if (table) {
    std::uniform_real_distribution<double> step(0.1, 1.0);
    double el = g.el_max_deg - 0.05;
    for (int u = 0; u < rows; ++u) {
      g.row_elevation_deg.push_back(el);
      el -= step(rng) * (g.el_max_deg - g.el_min_deg) / rows;
    }
  }
  return g;
}

RangeImage make_image(const Case& k, std::mt19937& rng) {
  const int rows = k.grid_rows * k.cell_rows, cols = k.grid_cols * k.cell_cols;
  RangeImage im = RangeImage::empty(make_geometry(rows, cols, k.elevation_table, rng));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::vector<double> cell_drop(static_cast<std::size_t>(k.grid_rows * k.grid_cols), k.drop);
  std::vector<double> cell_constant(cell_drop.size(), 0.0);
  for (std::size_t c = 0; c < cell_drop.size(); ++c) {
    if (k.drop == kMixed) cell_drop[c] = kMixedDrops[rng() % std::size(kMixedDrops)];
    if (unit(rng) < k.constant_cells) cell_constant[c] = 1.0 + 79.0 * unit(rng);
  }
  for (int u = 0; u < rows; ++u)
    for (int v = 0; v < cols; ++v) {
      const std::size_t c = static_cast<std::size_t>((u / k.cell_rows) * k.grid_cols + v / k.cell_cols);
      const std::size_t px = static_cast<std::size_t>(u) * cols + v;
      im.intensity[px] = static_cast<float>(unit(rng));
      if (unit(rng) < cell_drop[c]) continue;
      double r = 0;
      if (cell_constant[c] > 0) {
        r = cell_constant[c];
      } else {
        switch (k.pattern) {
          case Pattern::smooth:
            r = 30 + 20 * std::sin(u / 7.0) * std::cos(v / 11.0) + noise(rng);
            break;
          case Pattern::scattered: r = 1.0 + 79.0 * unit(rng); break;
          case Pattern::quantized: r = 5.0 * (1 + static_cast<int>(rng() % 3)); break;
        }
      }
      im.range[px] = static_cast<float>(r);
    }
  return im;
}

void expect_same(const FrameScore& got, const FrameScore& want) {
  ASSERT_EQ(got.n.size(), want.n.size());
  ASSERT_EQ(got.moran.size(), want.moran.size());
  EXPECT_EQ(got.grid.rows, want.grid.rows);
  EXPECT_EQ(got.grid.cols, want.grid.cols);
  EXPECT_EQ(got.status, want.status);
  EXPECT_EQ(got.cells_occupied, want.cells_occupied);
  int reported = 0;
  for (std::size_t c = 0; c < want.n.size() && reported < 5; ++c) {
    const bool ok = got.n[c] == want.n[c] &&
                    std::isnan(got.moran[c]) == std::isnan(want.moran[c]) &&
                    (std::isnan(want.moran[c]) ||
                     std::abs(got.moran[c] - want.moran[c]) <= kMoranTolerance) &&
                    std::isnan(got.multiplier[c]) == std::isnan(want.multiplier[c]) &&
                    (std::isnan(want.multiplier[c]) ||
                     std::abs(got.multiplier[c] - want.multiplier[c]) <= 1e-9 * want.multiplier[c]) &&
                    std::isnan(got.mean_intensity[c]) == std::isnan(want.mean_intensity[c]);
    if (!ok) {
      ++reported;
      ADD_FAILURE() << "cell " << c << " (row " << c / std::max(1, want.grid.cols) << ", col "
                    << c % std::max(1, want.grid.cols) << "): n " << got.n[c] << " vs "
                    << want.n[c] << ", I " << got.moran[c] << " vs " << want.moran[c] << ", K "
                    << got.multiplier[c] << " vs " << want.multiplier[c];
    }
  }
  ASSERT_EQ(got.score.has_value(), want.score.has_value());
  if (want.score) {
    EXPECT_NEAR(*got.score, *want.score, kScoreTolerance);
  }
}

FrameScore reference_score(const RangeImage& im, const MetricConfig& c) {
  auto r = make_reference_scorer()->score(im, c);
  EXPECT_TRUE(r.ok()) << r.error().message;
  return r.ok() ? std::move(r).value() : FrameScore{};
}

std::unique_ptr<Scorer> cpu_scorer() {
  auto s = make_scorer(Backend::cpu);
  EXPECT_TRUE(s.ok()) << s.error().message;
  return s.ok() ? std::move(s).value() : nullptr;
}

void check_case(Scorer& cpu, const Case& k) {
  SCOPED_TRACE(k.describe());
  std::mt19937 rng(k.seed);
  const RangeImage im = make_image(k, rng);
  auto got = cpu.score(im, k.config());
  ASSERT_TRUE(got.ok()) << got.error().message;
  expect_same(*got, reference_score(im, k.config()));
}

// The reference visits every pair in double; a case's grid shrinks until its cells hold at
// most this many pairs, which keeps the whole binary within seconds.
constexpr double kPairBudget = 6e6;

Case fit_budget(Case k) {
  const double p = static_cast<double>(k.cell_rows) * k.cell_cols;
  while (k.grid_rows * k.grid_cols > 1 && k.grid_rows * k.grid_cols * p * p > kPairBudget) {
    if (k.grid_cols >= k.grid_rows) k.grid_cols = (k.grid_cols + 1) / 2;
    else k.grid_rows = (k.grid_rows + 1) / 2;
  }
  return k;
}

TEST(CpuScorer, IsRegistered) {
  const auto names = backend_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "cpu"), names.end());
  EXPECT_EQ(parse_backend("cpu").value(), Backend::cpu);
  auto s = cpu_scorer();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->backend(), Backend::cpu);
  EXPECT_EQ(s->device(), "cpu");
}

// Every cell size against the reference, with cells of every occupancy in one image.
TEST(CpuScorer, MatchesReferenceOverCellSizes) {
  auto cpu = cpu_scorer();
  ASSERT_TRUE(cpu);
  const std::pair<int, int> sizes[] = {{1, 1}, {1, 2}, {2, 3}, {3, 5},  {4, 4},  {4, 32},
                                       {7, 33}, {8, 64}, {16, 16}, {13, 27}, {32, 32}, {64, 64}};
  uint32_t seed = 100;
  for (auto [a, b] : sizes)
    for (Pattern pattern : {Pattern::smooth, Pattern::scattered})
      for (bool table : {false, true}) {
        Case k = grid_of(a, b, 23, 29, kMixed);
        k.pattern = pattern;
        k.elevation_table = table;
        k.seed = ++seed;
        check_case(*cpu, fit_budget(k));
      }
}

// Uniform sparsity levels from full to empty, through each weighting and policy.
TEST(CpuScorer, MatchesReferenceOverSparsity) {
  auto cpu = cpu_scorer();
  ASSERT_TRUE(cpu);
  uint32_t seed = 500;
  for (double drop : {0.0, 0.02, 0.2, 0.5, 0.8, 0.9, 0.97, 1.0})
    for (Weights w : {Weights::inverse_square, Weights::uniform})
      for (EmptyCells e : {EmptyCells::skip, EmptyCells::zero}) {
        Case k = grid_of(8, 64, 3, 7, drop);
        k.pattern = drop < 0.5 ? Pattern::smooth : Pattern::scattered;
        k.weights = w;
        k.empty_cells = e;
        k.gamma_ref = (seed % 2) == 0;
        k.elevation_table = (seed % 3) == 0;
        k.seed = ++seed;
        check_case(*cpu, fit_budget(k));
      }
}

// Ties and constant cells, and the intensity multiplier on.
TEST(CpuScorer, MatchesReferenceOnQuantizedRangesAndConstantCells) {
  auto cpu = cpu_scorer();
  ASSERT_TRUE(cpu);
  uint32_t seed = 900;
  for (auto [a, b] : {std::pair{2, 3}, std::pair{3, 5}, std::pair{8, 64}})
    for (Weights w : {Weights::inverse_square, Weights::uniform}) {
      Case k = grid_of(a, b, 11, 13, kMixed);
      k.pattern = Pattern::quantized;
      k.constant_cells = 0.3;
      k.weights = w;
      k.gamma_ref = true;
      k.seed = ++seed;
      check_case(*cpu, fit_budget(k));
    }
}

// One scorer through frames of changing geometry and configuration, its caches included: a big
// frame then smaller ones, a table then none, the same geometry again, and a mixed batch.
TEST(CpuScorer, ScoresFrameAfterFrameThroughOneScorer) {
  auto cpu = cpu_scorer();
  ASSERT_TRUE(cpu);
  const Case big = grid_of(8, 64, 4, 8, kMixed);
  const Case small = grid_of(8, 64, 2, 3, kMixed);
  Case table = small;
  table.elevation_table = true;
  const Case odd = grid_of(7, 33, 5, 6, kMixed);
  Case uniform = small;
  uniform.weights = Weights::uniform;
  uint32_t seed = 1300;
  for (Case k : {big, small, table, small, odd, big, uniform, table, big}) {
    k.seed = ++seed;
    check_case(*cpu, k);
  }

  // A batch of mixed geometries scores each frame as alone.
  std::vector<RangeImage> frames;
  std::vector<FrameScore> want;
  for (Case k : {big, big, small, small, big}) {
    k.seed = ++seed;
    std::mt19937 rng(k.seed);
    frames.push_back(make_image(k, rng));
    want.push_back(reference_score(frames.back(), big.config()));
  }
  auto got = cpu->score_batch(frames, big.config());
  ASSERT_TRUE(got.ok()) << got.error().message;
  ASSERT_EQ(got->size(), frames.size());
  for (std::size_t f = 0; f < frames.size(); ++f) {
    SCOPED_TRACE("batch frame " + std::to_string(f));
    expect_same((*got)[f], want[f]);
  }
}

TEST(CpuScorer, EmptyFrameHasNoScore) {
  auto cpu = cpu_scorer();
  ASSERT_TRUE(cpu);
  Case k;
  k.drop = 1.0;
  std::mt19937 rng(1);
  auto got = cpu->score(make_image(k, rng), k.config());
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->status, FrameStatus::no_returns);
  EXPECT_FALSE(got->score.has_value());
}

// Non-finite input reaches the same status as the reference (an infinite range, a NaN
// intensity with the multiplier on).
TEST(CpuScorer, NonFiniteInputMatchesReference) {
  auto cpu = cpu_scorer();
  ASSERT_TRUE(cpu);
  Case k = grid_of(8, 64, 2, 2, 0.0);
  k.gamma_ref = true;
  std::mt19937 rng(7);
  RangeImage im = make_image(k, rng);
  im.range[5] = std::numeric_limits<float>::infinity();
  im.intensity[static_cast<std::size_t>(im.cols()) * 9 + 70] = std::numeric_limits<float>::quiet_NaN();
  auto got = cpu->score(im, k.config());
  ASSERT_TRUE(got.ok());
  expect_same(*got, reference_score(im, k.config()));
}

TEST(CpuScorer, RejectsCellsThatDoNotDivideTheImage) {
  auto cpu = cpu_scorer();
  ASSERT_TRUE(cpu);
  Case k;
  std::mt19937 rng(1);
  RangeImage im = make_image(k, rng);
  MetricConfig c = k.config();
  c.cell_cols = 60;
  auto got = cpu->score(im, c);
  ASSERT_FALSE(got.ok());
  EXPECT_EQ(got.error().code, Errc::invalid_argument);
}

RangeImage project_file(const std::string& relative, const ImageGeometry& g) {
  auto cloud = read_bin(test::data_path(relative), BinFields::xyzi);
  EXPECT_TRUE(cloud.ok()) << cloud.error().message;
  if (!cloud.ok()) return RangeImage::empty(g);
  auto im = project(*cloud, g);
  EXPECT_TRUE(im.ok()) << im.error().message;
  return im.ok() ? std::move(im).value() : RangeImage::empty(g);
}

TEST(CpuScorer, MatchesReferenceOnKittiFrame) {
  LIDARQ_REQUIRE_DATA();
  ImageGeometry g;  // 64 x 2048, +3 / -25 degrees
  const RangeImage im = project_file("kitti_hdl64/000000.bin", g);
  auto cpu = cpu_scorer();
  ASSERT_TRUE(cpu);
  for (Weights w : {Weights::inverse_square, Weights::uniform}) {
    MetricConfig c;  // 8 x 64 cells
    c.weights = w;
    c.gamma_ref = 0.3;
    SCOPED_TRACE(std::string("kitti_hdl64/000000.bin 64x2048 8x64 ") + to_string(w));
    auto got = cpu->score(im, c);
    ASSERT_TRUE(got.ok()) << got.error().message;
    expect_same(*got, reference_score(im, c));
  }
}

// The WADS sensor's own beam table: unevenly spaced rows, so every band has its own weights.
TEST(CpuScorer, MatchesReferenceOnWadsFrameWithElevationTable) {
  LIDARQ_REQUIRE_DATA();
  std::ifstream in(test::data_path("wads_snow_sample/elevations_deg.txt"));
  std::vector<double> table;
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') table.push_back(std::stod(line));
  ASSERT_EQ(table.size(), 64u);
  std::reverse(table.begin(), table.end());  // row 0 is the highest beam
  ImageGeometry g;
  g.el_max_deg = table.front() + 0.5;
  g.el_min_deg = table.back() - 0.5;
  g.row_elevation_deg = table;
  const RangeImage im = project_file("wads_snow_sample/sample.bin", g);
  auto cpu = cpu_scorer();
  ASSERT_TRUE(cpu);
  MetricConfig c;
  c.gamma_ref = 10.0;
  SCOPED_TRACE("wads_snow_sample/sample.bin 64x2048 with elevation table, 8x64");
  auto got = cpu->score(im, c);
  ASSERT_TRUE(got.ok()) << got.error().message;
  expect_same(*got, reference_score(im, c));
}

}  // namespace
}  // namespace lidarq
