// The Vulkan scorer against lidarq's double-precision reference scorer on random range images
// of awkward sizes, on edge cases and on real frames, with the subgroup reductions, the
// shared-memory fallback, the staged-buffer path, the per-pixel pair kernel (the tiled one is
// the default), batches of frames in one submission and two frames in flight (start/collect). Every scorer runs under the validation
// layer, and each test fails on any message, checked after the scorer (device, instance) is
// gone.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <random>
#include <sstream>

#include "vulkan/vulkan_scorer.hpp"  // for the tuning knobs and device-time accessor
#include "lidarq/io.hpp"
#include "lidarq/projection.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

// Tolerances of the float32 device path against the double reference.
constexpr double kCellTolerance = 1e-4;   // |dI| and |d(K I)| per cell
constexpr double kScoreTolerance = 1e-5;  // |d score|

// The worst differences seen over the whole run, printed at the end for the issue notes.
struct Worst {
  double moran = 0, contribution = 0, score = 0;
  std::string moran_case, score_case;
} g_worst;

class ReportWorst : public ::testing::Environment {
 public:
  void TearDown() override {
    std::printf("[vulkan vs reference] max |dI| = %.3g (%s), max |d(K*I)| = %.3g, "
                "max |dscore| = %.3g (%s)\n",
                g_worst.moran, g_worst.moran_case.c_str(), g_worst.contribution, g_worst.score,
                g_worst.score_case.c_str());
  }
};
const auto* const g_report = ::testing::AddGlobalTestEnvironment(new ReportWorst);

enum class Structure { smooth, scattered, constant_cells };
const char* to_string(Structure s) {
  switch (s) {
    case Structure::smooth: return "smooth";
    case Structure::scattered: return "scattered";
    case Structure::constant_cells: return "constant-cells";
  }
  return "?";
}

// One random frame and the configuration it is scored with.
struct Case {
  int grid_rows = 1, grid_cols = 1;  // V x H cells
  MetricConfig config;
  double valid = 1.0;  // fraction of pixels with a return
  Structure structure = Structure::smooth;
  bool elevation_table = false;
  uint32_t seed = 1;

  std::string describe() const {
    std::ostringstream s;
    s << "cells " << config.cell_rows << "x" << config.cell_cols << ", grid " << grid_rows << "x"
      << grid_cols << " (image " << grid_rows * config.cell_rows << "x"
      << grid_cols * config.cell_cols << "), valid " << valid << ", " << to_string(structure)
      << ", weights " << to_string(config.weights) << ", empty " << to_string(config.empty_cells)
      << ", gamma_ref " << (config.gamma_ref ? std::to_string(*config.gamma_ref) : "off")
      << ", k " << config.k << (elevation_table ? ", elevation table" : "") << ", seed " << seed;
    return s.str();
  }
};

Case make_case(int cell_rows, int cell_cols, int grid_rows, int grid_cols, double valid,
               Structure structure, uint32_t seed) {
  Case c;
  c.config.cell_rows = cell_rows;
  c.config.cell_cols = cell_cols;
  c.grid_rows = grid_rows;
  c.grid_cols = grid_cols;
  c.valid = valid;
  c.structure = structure;
  c.seed = seed;
  return c;
}

ImageGeometry geometry_of(const Case& c) {
  ImageGeometry g;
  g.rows = c.grid_rows * c.config.cell_rows;
  g.cols = c.grid_cols * c.config.cell_cols;
  g.el_max_deg = 3.0;
  g.el_min_deg = -25.0;
  if (c.elevation_table) {
    // Unevenly spaced beams, dense near the horizon like real sensors.
    std::mt19937 rng(c.seed ^ 0x5eedu);
    const double mean_step = std::min(0.5, 50.0 / g.rows);  // keep within [-90, 90]
    std::uniform_real_distribution<double> step(0.2 * mean_step, 1.8 * mean_step);
    double el = 3.0;
    for (int u = 0; u < g.rows; ++u) {
      g.row_elevation_deg.push_back(el);
      el -= step(rng);
    }
    g.el_min_deg = el;
  }
  return g;
}

RangeImage make_image(const Case& c) {
  RangeImage im = RangeImage::empty(geometry_of(c));
  std::mt19937 rng(c.seed);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  const int a = c.config.cell_rows, b = c.config.cell_cols;
  std::vector<float> cell_range(static_cast<std::size_t>(c.grid_rows * c.grid_cols));
  for (float& r : cell_range) r = 2.0f + 70.0f * uniform(rng);
  for (int u = 0; u < im.rows(); ++u) {
    for (int v = 0; v < im.cols(); ++v) {
      const std::size_t i = static_cast<std::size_t>(u) * im.cols() + v;
      if (uniform(rng) >= c.valid) continue;
      float r = 0;
      switch (c.structure) {
        case Structure::smooth:
          r = 30.0f + 12.0f * std::sin(0.21f * u) * std::cos(0.037f * v) + 0.2f * uniform(rng);
          break;
        case Structure::scattered: r = 1.0f + 79.0f * uniform(rng); break;
        case Structure::constant_cells:
          r = cell_range[static_cast<std::size_t>((u / a) * c.grid_cols + v / b)];
          break;
      }
      im.range[i] = r;
      im.intensity[i] = c.structure == Structure::smooth ? 0.3f + 0.2f * std::sin(0.1f * v)
                                                          : uniform(rng);
    }
  }
  return im;
}

bool same_nan(double a, double b) { return std::isnan(a) == std::isnan(b); }

// Compares two scored frames cell by cell; at most a few cell failures are reported.
void expect_match(const FrameScore& ref, const FrameScore& got, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(got.grid.cells(), ref.grid.cells());
  ASSERT_EQ(got.n.size(), ref.n.size());
  ASSERT_EQ(got.moran.size(), ref.moran.size());
  EXPECT_EQ(got.grid.rows, ref.grid.rows);
  EXPECT_EQ(got.grid.cols, ref.grid.cols);
  int reported = 0;
  for (std::size_t c = 0; c < ref.n.size(); ++c) {
    const double dI = std::abs(got.moran[c] - ref.moran[c]);
    const double dKI =
        std::abs(got.multiplier[c] * got.moran[c] - ref.multiplier[c] * ref.moran[c]);
    const double dgamma = std::abs(got.mean_intensity[c] - ref.mean_intensity[c]);
    const bool ok = got.n[c] == ref.n[c] && same_nan(got.moran[c], ref.moran[c]) &&
                    same_nan(got.mean_intensity[c], ref.mean_intensity[c]) &&
                    (std::isnan(ref.moran[c]) || (dI <= kCellTolerance && dKI <= kCellTolerance)) &&
                    (std::isnan(ref.mean_intensity[c]) || dgamma <= 1e-5 * (1 + std::abs(ref.mean_intensity[c]))) &&
                    std::abs(got.multiplier[c] - ref.multiplier[c]) <= 1e-5 * ref.multiplier[c];
    if (!std::isnan(ref.moran[c]) && !std::isnan(got.moran[c])) {
      if (dI > g_worst.moran) {
        g_worst.moran = dI;
        g_worst.moran_case = what;
      }
      g_worst.contribution = std::max(g_worst.contribution, dKI);
    }
    if (!ok && reported++ < 5)
      ADD_FAILURE() << "cell " << c << ": n " << got.n[c] << " vs " << ref.n[c] << ", I "
                    << got.moran[c] << " vs " << ref.moran[c] << ", K " << got.multiplier[c]
                    << " vs " << ref.multiplier[c] << ", mean intensity " << got.mean_intensity[c]
                    << " vs " << ref.mean_intensity[c];
  }
  EXPECT_EQ(got.status, ref.status);
  EXPECT_EQ(got.cells_occupied, ref.cells_occupied);
  ASSERT_EQ(got.score.has_value(), ref.score.has_value());
  if (ref.score) {
    const double d = std::abs(*got.score - *ref.score);
    if (d > g_worst.score) {
      g_worst.score = d;
      g_worst.score_case = what;
    }
    EXPECT_LE(d, kScoreTolerance) << "score " << *got.score << " vs " << *ref.score;
  }
}

void score_and_compare(Scorer& vulkan, const RangeImage& image, const MetricConfig& config,
                       const std::string& what) {
  auto ref = make_reference_scorer()->score(image, config);
  ASSERT_TRUE(ref.ok()) << what << ": " << ref.error().message;
  auto got = vulkan.score(image, config);
  ASSERT_TRUE(got.ok()) << what << ": " << got.error().message;
  expect_match(*ref, *got, what);
}

// The random cases: every cell size with several sparsities, structures and options, each
// option cycling so that every one meets every cell size. Grids are awkward (23 x 29) where
// the O(n^2) reference allows and shrink for big cells to keep the suite fast.
std::vector<Case> random_cases() {
  const std::vector<std::pair<int, int>> cell_sizes = {
      {1, 1}, {2, 3}, {3, 5}, {1, 7}, {5, 1}, {7, 33}, {13, 11}, {8, 64}, {16, 16}, {64, 64}};
  const std::vector<double> sparsities = {1.0, 0.5, 0.05, 0.0, 0.9};
  const std::vector<Structure> structures = {Structure::smooth, Structure::scattered,
                                             Structure::constant_cells};
  std::vector<Case> cases;
  uint32_t seed = 1;
  for (auto [a, b] : cell_sizes) {
    const double cell_pixels = double(a) * b;
    const double budget = 1.2e7;  // reference pairs per frame
    int gr = 23, gc = 29;
    while (gr * gc * cell_pixels * cell_pixels > budget && gr * gc > 2) {
      if (gr >= gc) gr = std::max(1, gr / 2); else gc = std::max(1, gc / 2);
    }
    for (int variant = 0; variant < 5; ++variant) {
      Case c = make_case(a, b, gr, gc, sparsities[variant % sparsities.size()],
                         structures[(variant + a) % structures.size()], seed++);
      c.config.weights = variant % 2 == 0 ? Weights::inverse_square : Weights::uniform;
      if (variant == 1 || variant == 3) c.config.weights = Weights::inverse_square;
      c.config.empty_cells = (variant + b) % 2 == 0 ? EmptyCells::skip : EmptyCells::zero;
      if (variant % 3 != 1) c.config.gamma_ref = 0.5;
      c.config.k = variant == 2 ? 2.0 : 1.0;
      c.elevation_table = variant == 3 || variant == 4;
      cases.push_back(c);
    }
  }
  return cases;
}

enum class Path { default_path, shared_reduction, staged_buffers, pixel_pairs, storage_inputs };
const char* to_string(Path p) {
  switch (p) {
    case Path::default_path: return "default";
    case Path::shared_reduction: return "shared-memory reduction";
    case Path::staged_buffers: return "staged buffers";
    case Path::pixel_pairs: return "per-pixel pair kernel";
    case Path::storage_inputs: return "inputs read as a storage buffer";
  }
  return "?";
}

// Runs `body` on a Vulkan scorer of `path` under the validation layer, then fails the test on
// any message, including those of the scorer's device and instance teardown.
template <class Body>
void with_scorer(Path path, Body body) {
  auto log = std::make_shared<ValidationLog>();
  {
    ScorerOptions options;
    options.validation = log;
    VulkanTuning tuning;
    tuning.force_shared_reduction = path == Path::shared_reduction;
    tuning.force_staging = path == Path::staged_buffers;
    tuning.force_workgroup_kernels = path == Path::pixel_pairs;
    tuning.force_storage_inputs = path == Path::storage_inputs;
    auto scorer = make_vulkan_scorer(options, tuning);
    ASSERT_TRUE(scorer.ok()) << "make_vulkan_scorer: " << scorer.error().message;
    body(**scorer);
  }
  test::expect_no_validation_messages(*log);
}

class VulkanVsReference : public ::testing::TestWithParam<Path> {};

TEST_P(VulkanVsReference, RandomFramesThroughOneScorer) {
  with_scorer(GetParam(), [](VulkanScorer& scorer) {
    if (GetParam() == Path::default_path && !scorer.device_info().subgroup_arithmetic())
      GTEST_SKIP() << scorer.device() << " has no subgroup arithmetic in compute";
    EXPECT_EQ(scorer.uses_subgroups(), GetParam() != Path::shared_reduction);
    // The staged path runs a subset: it changes the transfers, not the arithmetic.
    const auto cases = random_cases();
    for (std::size_t i = 0; i < cases.size(); ++i) {
      if (GetParam() == Path::staged_buffers && i % 4 != 0) continue;
      if ((GetParam() == Path::pixel_pairs || GetParam() == Path::storage_inputs) && i % 2 != 0)
        continue;
      const Case& c = cases[i];
      score_and_compare(scorer, make_image(c), c.config,
                        std::string(to_string(GetParam())) + ": " + c.describe());
      if (::testing::Test::HasFatalFailure()) return;
    }
  });
}

INSTANTIATE_TEST_SUITE_P(Paths, VulkanVsReference,
                         ::testing::Values(Path::default_path, Path::shared_reduction,
                                           Path::staged_buffers, Path::pixel_pairs,
                                           Path::storage_inputs),
                         [](const auto& info) {
                           switch (info.param) {
                             case Path::default_path: return std::string("Subgroup");
                             case Path::shared_reduction: return std::string("SharedMemory");
                             case Path::staged_buffers: return std::string("Staged");
                             case Path::pixel_pairs: return std::string("PixelPairs");
                             case Path::storage_inputs: return std::string("StorageInputs");
                           }
                           return std::string("Unknown");
                         });

// Fully populated 64 x 64 cells: 16.7M pairs each, far beyond what one invocation may loop on
// lavapipe. Both reductions and both pair kernels.
TEST(VulkanScorer, FullLargeCellsAreExact) {
  for (Path path : {Path::default_path, Path::shared_reduction, Path::pixel_pairs}) {
    with_scorer(path, [path](VulkanScorer& scorer) {
      for (Structure s : {Structure::scattered, Structure::smooth}) {
        Case c = make_case(64, 64, 1, 2, 1.0, s, 77);
        c.config.gamma_ref = 0.4;
        score_and_compare(scorer, make_image(c), c.config,
                          std::string(to_string(path)) + ": " + c.describe());
      }
    });
  }
}

// Cells bigger than one chunk of pixels j (kPairChunk = 4096) need several chunks.
TEST(VulkanScorer, CellsLargerThanOneChunk) {
  with_scorer(Path::default_path, [](VulkanScorer& scorer) {
    const Case c = make_case(40, 150, 1, 1, 0.9, Structure::smooth, 5);  // 2 chunks, 24 blocks
    score_and_compare(scorer, make_image(c), c.config, c.describe());
  });
}

// The tiled kernel's lanes are the cells of a row band: bands wider than one workgroup (64
// cells), bands narrower than a subgroup, and cell widths that are not a multiple of a segment.
TEST(VulkanScorer, TiledKernelBandShapes) {
  with_scorer(Path::default_path, [](VulkanScorer& scorer) {
    for (auto [a, b, gr, gc] : {std::array{2, 8, 3, 150}, std::array{3, 9, 2, 3},
                                std::array{5, 17, 4, 65}, std::array{1, 200, 2, 2}}) {
      Case c = make_case(a, b, gr, gc, 0.8, Structure::scattered, static_cast<uint32_t>(a * b));
      c.config.gamma_ref = 0.5;
      score_and_compare(scorer, make_image(c), c.config, c.describe());
    }
  });
}

// A batch is one submission of stacked frames; every frame must come out as if scored alone,
// for every reduction and buffer path, including a batch longer than one submission holds.
TEST(VulkanScorer, BatchEqualsFrameByFrame) {
  for (Path path : {Path::default_path, Path::shared_reduction, Path::staged_buffers,
                    Path::pixel_pairs}) {
    with_scorer(path, [path](VulkanScorer& scorer) {
      std::vector<RangeImage> images;
      for (uint32_t seed = 1; seed <= 5; ++seed) {
        Case c = make_case(4, 16, 3, 7, seed == 3 ? 0.0 : 0.85,
                           seed % 2 ? Structure::smooth : Structure::scattered, seed);
        c.elevation_table = seed == 4;  // other angles, same grid: still one submission
        images.push_back(make_image(c));
      }
      MetricConfig config = make_case(4, 16, 3, 7, 1, Structure::smooth, 1).config;
      config.gamma_ref = 0.4;
      auto batch = scorer.score_batch(images, config);
      ASSERT_TRUE(batch.ok()) << batch.error().message;
      ASSERT_EQ(batch->size(), images.size());
      EXPECT_EQ(scorer.last_transfer_bytes().upload,
                images.size() * (2 * images[0].range.size() + images[0].rows()) * sizeof(float))
          << "the batch went out in more than one submission";
      for (std::size_t f = 0; f < images.size(); ++f) {
        auto one = scorer.score(images[f], config);
        ASSERT_TRUE(one.ok()) << one.error().message;
        const std::string what = std::string(to_string(path)) + ": frame " + std::to_string(f);
        expect_match(*one, (*batch)[f], what + " batch vs alone");
        auto ref = make_reference_scorer()->score(images[f], config);
        ASSERT_TRUE(ref.ok());
        expect_match(*ref, (*batch)[f], what + " batch vs reference");
      }
      EXPECT_EQ((*batch)[2].status, FrameStatus::no_returns);
    });
  }
}

// Frames of different grids cannot share a stacked image: the batch is cut into runs of one
// grid, each scored in its own submission, and the order of the results is kept.
TEST(VulkanScorer, BatchOfMixedGeometries) {
  with_scorer(Path::default_path, [](VulkanScorer& scorer) {
    MetricConfig config;
    config.cell_rows = 4;
    config.cell_cols = 8;
    std::vector<RangeImage> images;
    for (auto [gr, gc] : {std::pair{2, 3}, std::pair{2, 3}, std::pair{5, 2}, std::pair{2, 3}})
      images.push_back(make_image(make_case(4, 8, gr, gc, 0.9, Structure::smooth,
                                            static_cast<uint32_t>(images.size() + 1))));
    images[1].geometry.az_max_deg = 90.0;  // same grid, other column spacing: its own run
    auto batch = scorer.score_batch(images, config);
    ASSERT_TRUE(batch.ok()) << batch.error().message;
    ASSERT_EQ(batch->size(), images.size());
    for (std::size_t f = 0; f < images.size(); ++f) {
      auto ref = make_reference_scorer()->score(images[f], config);
      ASSERT_TRUE(ref.ok());
      expect_match(*ref, (*batch)[f], "mixed batch, frame " + std::to_string(f));
    }
    // One bad frame fails the batch with the frame's own error.
    images[2].range.pop_back();
    auto bad = scorer.score_batch(images, config);
    ASSERT_FALSE(bad.ok());
  });
}

// A submission of the empty kernel and the pipeline timer: what the benchmark reports.
TEST(VulkanScorer, EmptySubmissionAndPipelineTime) {
  with_scorer(Path::default_path, [](VulkanScorer& scorer) {
    EXPECT_EQ(scorer.pipeline_creation_ms(), 0.0);
    auto ms = scorer.empty_submission_ms();
    ASSERT_TRUE(ms.ok()) << ms.error().message;
    EXPECT_GT(*ms, 0.0);
    EXPECT_GT(scorer.pipeline_creation_ms(), 0.0);
    const Case c = make_case(4, 8, 2, 2, 1.0, Structure::smooth, 3);
    ASSERT_TRUE(scorer.score(make_image(c), c.config).ok());
    EXPECT_EQ(scorer.last_transfer_bytes().readback,
              4 * sizeof(float) * 4 + 4 * sizeof(float));  // 4 cells, 1 frame, 16 bytes each
  });
}

TEST(VulkanScorer, BuffersAreReusedAcrossFrames) {
  with_scorer(Path::default_path, [](VulkanScorer& scorer) {
    Case small = make_case(4, 8, 3, 5, 0.7, Structure::scattered, 1);
    Case big = make_case(4, 8, 16, 32, 0.7, Structure::scattered, 2);
    score_and_compare(scorer, make_image(small), small.config, "small: " + small.describe());
    const int after_small = scorer.buffer_allocations();
    score_and_compare(scorer, make_image(big), big.config, "big: " + big.describe());
    const int after_big = scorer.buffer_allocations();
    EXPECT_GT(after_big, after_small);
    for (uint32_t seed = 10; seed < 13; ++seed) {
      small.seed = big.seed = seed;
      score_and_compare(scorer, make_image(small), small.config, "small again: " + small.describe());
      score_and_compare(scorer, make_image(big), big.config, "big again: " + big.describe());
    }
    EXPECT_EQ(scorer.buffer_allocations(), after_big) << "a steady-state frame allocated";
  });
}

TEST(VulkanScorer, FactoryAndFrameWithoutReturns) {
  auto log = std::make_shared<ValidationLog>();
  {
    auto scorer = test::make_checked_scorer(Backend::vulkan, log);
    ASSERT_TRUE(scorer);
    EXPECT_EQ(scorer->backend(), Backend::vulkan);
    EXPECT_FALSE(scorer->device().empty());
    for (EmptyCells e : {EmptyCells::skip, EmptyCells::zero}) {
      Case c = make_case(8, 64, 2, 3, 0.0, Structure::smooth, 1);
      c.config.empty_cells = e;
      auto got = scorer->score(make_image(c), c.config);
      ASSERT_TRUE(got.ok()) << got.error().message;
      EXPECT_EQ(got->status, FrameStatus::no_returns);
      EXPECT_FALSE(got->score.has_value());
      EXPECT_EQ(got->cells_occupied, 0);
      for (std::size_t i = 0; i < got->moran.size(); ++i) {
        EXPECT_TRUE(std::isnan(got->moran[i]));
        EXPECT_TRUE(std::isnan(got->mean_intensity[i]));
        EXPECT_EQ(got->multiplier[i], 1.0);
        EXPECT_EQ(got->n[i], 0);
      }
    }
  }
  test::expect_no_validation_messages(*log);
}

// A few pixels per cell: n = 1 and 2 give -1, equal ranges give +1.
TEST(VulkanScorer, SpecialCasesOfSmallAndConstantCells) {
  with_scorer(Path::default_path, [](VulkanScorer& scorer) {
    MetricConfig config;
    config.cell_rows = 2;
    config.cell_cols = 2;
    ImageGeometry g;
    g.rows = 2;
    g.cols = 8;
    RangeImage im = RangeImage::empty(g);
    im.range[0] = 10;                                 // cell 0: n = 1
    im.range[2] = 10, im.range[3] = 12;               // cell 1: n = 2
    im.range[4] = im.range[5] = im.range[12] = 7.5f;  // cell 2: constant, n = 3
    auto got = scorer.score(im, config);
    ASSERT_TRUE(got.ok()) << got.error().message;
    EXPECT_EQ(got->moran[0], -1.0);
    EXPECT_EQ(got->moran[1], -1.0);
    EXPECT_EQ(got->moran[2], 1.0);
    EXPECT_TRUE(std::isnan(got->moran[3]));
    score_and_compare(scorer, im, config, "special cases");
  });
}

TEST(VulkanScorer, RejectsAConfigurationThatDoesNotFit) {
  with_scorer(Path::default_path, [](VulkanScorer& scorer) {
    MetricConfig config;
    config.cell_rows = 5;  // does not divide 64
    auto got = scorer.score(RangeImage::empty(ImageGeometry{}), config);
    ASSERT_FALSE(got.ok());
    EXPECT_EQ(got.error().code, Errc::invalid_argument);
  });
}

TEST(VulkanScorer, DeviceBySelectorAndUnknownDevice) {
  auto log = std::make_shared<ValidationLog>();
  {
    ScorerOptions options;
    options.validation = log;
    options.device = "0";
    auto by_index = make_vulkan_scorer(options);
    ASSERT_TRUE(by_index.ok()) << by_index.error().message;
    options.device = (*by_index)->device().substr(0, 4);
    auto by_name = make_vulkan_scorer(options);
    ASSERT_TRUE(by_name.ok()) << by_name.error().message;
    EXPECT_EQ((*by_name)->device(), (*by_index)->device());
    options.device = "no-such-device-anywhere";
    auto none = make_vulkan_scorer(options);
    ASSERT_FALSE(none.ok());
    EXPECT_EQ(none.error().code, Errc::no_device);
    EXPECT_NE(none.error().message.find("does not match"), std::string::npos)
        << none.error().message;
  }
  test::expect_no_validation_messages(*log);
}

TEST(VulkanScorer, RecordsDeviceTime) {
  with_scorer(Path::default_path, [](VulkanScorer& scorer) {
    if (!scorer.device_info().timestamps) GTEST_SKIP() << scorer.device() << ": no timestamps";
    const Case c = make_case(8, 64, 2, 4, 1.0, Structure::smooth, 1);
    ASSERT_TRUE(scorer.score(make_image(c), c.config).ok());
    ASSERT_TRUE(scorer.last_device_time_ms().has_value());
    EXPECT_GT(*scorer.last_device_time_ms(), 0.0);
  });
}

// Double buffering: two frames in flight through start/collect, each in its own slot, of
// different grids and cell sizes so both slots grow their buffers, interleaved with
// synchronous score() calls that take whichever slot is free. Every result must equal the
// reference, on every buffer and reduction path.
TEST(VulkanScorer, TwoFramesInFlightMatchTheReference) {
  for (Path path : {Path::default_path, Path::shared_reduction, Path::staged_buffers}) {
    with_scorer(path, [path](VulkanScorer& scorer) {
      ASSERT_EQ(scorer.max_in_flight(), 2);
      std::vector<Case> cases;
      for (uint32_t seed = 1; seed <= 7; ++seed) {
        const bool big = seed % 3 == 0;
        Case c = make_case(big ? 8 : 4, big ? 32 : 16, big ? 4 : 3, big ? 9 : 7,
                           seed == 5 ? 0.0 : 0.8,
                           seed % 2 ? Structure::smooth : Structure::scattered, seed);
        c.elevation_table = seed == 4;
        if (seed % 2) c.config.gamma_ref = 0.4;
        cases.push_back(c);
      }
      std::vector<RangeImage> images;
      for (const Case& c : cases) images.push_back(make_image(c));
      auto reference = [&](std::size_t f) {
        auto r = make_reference_scorer()->score(images[f], cases[f].config);
        EXPECT_TRUE(r.ok());
        return std::move(r).value();
      };
      const std::string where = to_string(path);

      // Depth 2 over every frame: frame f+1 is submitted before frame f is collected.
      std::deque<std::pair<Ticket, std::size_t>> pending;
      int allocations_after_first_round = -1;
      for (int round = 0; round < 2; ++round) {
        for (std::size_t f = 0; f < images.size(); ++f) {
          if (pending.size() == 2) {
            auto [ticket, g] = pending.front();
            pending.pop_front();
            auto got = scorer.collect(ticket);
            ASSERT_TRUE(got.ok()) << where << ": " << got.error().message;
            expect_match(reference(g), *got, where + ": in flight, frame " + std::to_string(g));
          }
          // Each image is a temporary copy that dies at once: start() must have copied it.
          auto t = scorer.start(RangeImage(images[f]), cases[f].config);
          ASSERT_TRUE(t.ok()) << where << ": " << t.error().message;
          pending.push_back({*t, f});
        }
        for (; !pending.empty(); pending.pop_front()) {
          auto got = scorer.collect(pending.front().first);
          ASSERT_TRUE(got.ok()) << where << ": " << got.error().message;
          expect_match(reference(pending.front().second), *got, where + ": last in flight");
        }
        if (round == 0) allocations_after_first_round = scorer.buffer_allocations();
      }
      EXPECT_EQ(scorer.buffer_allocations(), allocations_after_first_round)
          << "the second round of the same frames allocated";

      // One in flight: a synchronous frame takes the other slot.
      auto first = scorer.start(images[0], cases[0].config);
      ASSERT_TRUE(first.ok());
      auto sync = scorer.score(images[2], cases[2].config);
      ASSERT_TRUE(sync.ok()) << sync.error().message;
      expect_match(reference(2), *sync, where + ": score() beside a frame in flight");
      // Two in flight: a third start and a synchronous score are refused, not queued.
      auto second = scorer.start(images[1], cases[1].config);
      ASSERT_TRUE(second.ok());
      auto third = scorer.start(images[3], cases[3].config);
      ASSERT_FALSE(third.ok());
      EXPECT_EQ(third.error().code, Errc::invalid_argument);
      auto refused = scorer.score(images[3], cases[3].config);
      ASSERT_FALSE(refused.ok());
      EXPECT_EQ(refused.error().code, Errc::invalid_argument);
      // Out of order is refused and changes nothing.
      auto wrong = scorer.collect(*second);
      ASSERT_FALSE(wrong.ok());
      EXPECT_EQ(wrong.error().code, Errc::invalid_argument);
      auto a = scorer.collect(*first);
      auto b = scorer.collect(*second);
      ASSERT_TRUE(a.ok() && b.ok());
      expect_match(reference(0), *a, where + ": first after the refusals");
      expect_match(reference(1), *b, where + ": second after the refusals");
      EXPECT_FALSE(scorer.collect(*second).ok()) << "collected twice";
      // A bad frame is refused at start and takes no slot.
      RangeImage bad = images[0];
      bad.range.pop_back();
      EXPECT_FALSE(scorer.start(bad, cases[0].config).ok());
      EXPECT_TRUE(scorer.start(images[0], cases[0].config).ok());
      EXPECT_TRUE(scorer.start(images[1], cases[1].config).ok());
      // Destroyed with both frames still in flight: the validation layer checks the teardown.
    });
  }
}

// Host backends score inside start(): one frame in flight at most, the same scores.
TEST(Scorer, HostBackendsStartAndCollectInOrder) {
  const Case c = make_case(4, 16, 3, 5, 0.8, Structure::scattered, 9);
  const RangeImage image = make_image(c);
  for (Backend backend : {Backend::cpu, Backend::reference}) {
    auto scorer = make_scorer(backend);
    ASSERT_TRUE(scorer.ok());
    Scorer& s = **scorer;
    EXPECT_EQ(s.max_in_flight(), 1);
    auto t = s.start(image, c.config);
    ASSERT_TRUE(t.ok());
    EXPECT_FALSE(s.start(image, c.config).ok()) << to_string(backend) << ": a second frame in flight";
    auto got = s.collect(*t);
    ASSERT_TRUE(got.ok());
    auto direct = s.score(image, c.config);
    ASSERT_TRUE(direct.ok());
    expect_match(*direct, *got, std::string(to_string(backend)) + ": start/collect vs score");
    EXPECT_FALSE(s.collect(*t).ok()) << to_string(backend) << ": collected twice";
  }
}

// Real frames projected to 64 x 2048: KITTI (clear) and WADS (snow), at the default 8 x 64
// cells and at 64 x 64.
struct RealFrame {
  const char* file;
  double fov_up;
  double gamma_ref;  // in the sensor's intensity scale
};

class RealFrames : public ::testing::TestWithParam<RealFrame> {};

TEST_P(RealFrames, MatchReference) {
  LIDARQ_REQUIRE_DATA();
  auto cloud = read_bin(test::data_path(GetParam().file), BinFields::xyzi);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  ImageGeometry g;
  g.rows = 64;
  g.cols = 2048;
  g.el_max_deg = GetParam().fov_up;
  g.el_min_deg = -25.0;
  auto image = project(*cloud, g);
  ASSERT_TRUE(image.ok()) << image.error().message;
  with_scorer(Path::default_path, [&](VulkanScorer& scorer) {
    for (auto [a, b] : {std::pair{8, 64}, std::pair{64, 64}}) {
      MetricConfig config;
      config.cell_rows = a;
      config.cell_cols = b;
      config.gamma_ref = GetParam().gamma_ref;
      score_and_compare(scorer, *image, config,
                        std::string(GetParam().file) + ", cells " + std::to_string(a) + "x" +
                            std::to_string(b));
    }
    // Both cell sizes in flight at once, one per slot.
    MetricConfig fine, coarse;
    fine.cell_rows = 8;
    fine.cell_cols = 64;
    coarse.cell_rows = coarse.cell_cols = 64;
    fine.gamma_ref = coarse.gamma_ref = GetParam().gamma_ref;
    auto t1 = scorer.start(*image, fine);
    auto t2 = scorer.start(*image, coarse);
    ASSERT_TRUE(t1.ok() && t2.ok());
    auto s1 = scorer.collect(*t1);
    auto s2 = scorer.collect(*t2);
    ASSERT_TRUE(s1.ok() && s2.ok());
    expect_match(*make_reference_scorer()->score(*image, fine), *s1, "in flight, 8x64");
    expect_match(*make_reference_scorer()->score(*image, coarse), *s2, "in flight, 64x64");
  });
}

INSTANTIATE_TEST_SUITE_P(Data, RealFrames,
                         ::testing::Values(RealFrame{"kitti_hdl64/000000.bin", 3.0, 0.3},
                                           RealFrame{"wads_snow_sample/sample.bin", 15.0, 12.0}),
                         [](const auto& info) {
                           return std::string(info.index == 0 ? "KittiHdl64" : "WadsSnow");
                         });

}  // namespace
}  // namespace lidarq
