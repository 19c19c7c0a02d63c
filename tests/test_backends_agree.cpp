// Every backend gives the reference's answer on the inputs where they once parted (issue 16),
// or refuses the frame with an error that says why: one table of crafted frames, each scored
// by reference, cpu and vulkan (lavapipe, validation on) and compared by core/agreement.hpp,
// the rule the metric fuzz target holds them to as well. Each case also states what the
// reference itself must say, so a case cannot pass by all backends being wrong together.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <random>

#include "core/agreement.hpp"
#include "cpu/band_weights.hpp"
#include "cpu/lower_product.hpp"
#include "cpu/thread_pool.hpp"
#include "lidarq/io.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/sensors.hpp"
#include "support/test_env.hpp"
#include "vulkan/frame_plan.hpp"
#include "vulkan/vulkan_scorer.hpp"

namespace lidarq {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// A smooth surface: ranges that vary slowly, so every cell has a clear positive I.
RangeImage smooth_image(int rows, int cols, float intensity = 0.5f) {
  ImageGeometry g;
  g.rows = rows;
  g.cols = cols;
  RangeImage im = RangeImage::empty(g);
  for (int u = 0; u < rows; ++u)
    for (int v = 0; v < cols; ++v) {
      const std::size_t i = static_cast<std::size_t>(u) * cols + v;
      im.range[i] = 10.0f + 0.01f * static_cast<float>(u) + 2.0f * std::sin(0.05f * static_cast<float>(v));
      im.intensity[i] = intensity;
    }
  return im;
}

// The same with a return at one pixel in `every` only: tall cells the O(n^2) reference can
// afford.
RangeImage sparse_image(int rows, int cols, int every) {
  RangeImage im = smooth_image(rows, cols);
  for (std::size_t i = 0; i < im.range.size(); ++i)
    if (i % static_cast<std::size_t>(every) != 0) im.range[i] = 0.0f;
  return im;
}

struct Case {
  std::string name;
  std::function<RangeImage()> image;
  MetricConfig config;
  FrameStatus reference_status = FrameStatus::ok;
  // What else the reference must say (empty: nothing more).
  std::function<void(const FrameScore&)> check_reference;
  bool host_backends = true;           // false: too big for the O(n^2) host paths
  std::string vulkan_refuses;          // non-empty: Vulkan must refuse, with this in the error
};

MetricConfig cells(int a, int b, std::optional<double> gamma_ref = std::nullopt) {
  MetricConfig c;
  c.cell_rows = a;
  c.cell_cols = b;
  c.gamma_ref = gamma_ref;
  return c;
}

std::vector<Case> cases() {
  std::vector<Case> out;
  // 1. NaN intensities: with --gamma-ref the cells holding them have K = NaN on every backend
  //    (Vulkan's clamp used to drop the NaN: K = 1, status ok).
  out.push_back({"ten NaN intensities, gamma-ref 0.3", [] {
                   RangeImage im = smooth_image(8, 128, 0.3f);
                   for (int k = 0; k < 10; ++k) im.intensity[static_cast<std::size_t>(97 * k + 5)] = kNaN;
                   return im;
                 },
                 cells(4, 16, 0.3), FrameStatus::non_finite, nullptr});
  out.push_back({"ten NaN intensities, multiplier off", [] {
                   RangeImage im = smooth_image(8, 128, 0.3f);
                   for (int k = 0; k < 10; ++k) im.intensity[static_cast<std::size_t>(97 * k + 5)] = kNaN;
                   return im;
                 },
                 cells(4, 16), FrameStatus::ok, [](const FrameScore& f) {
                   EXPECT_TRUE(std::isnan(f.mean_intensity[0]));  // pixel 5 is in cell 0
                   EXPECT_FALSE(std::isnan(f.mean_intensity[1]));
                 }});
  // Infinite and absurdly large intensities are corrupt like NaN (the float sums of the device
  // could not carry them; the reference's double sums could).
  for (float bad : {kInf, -kInf, 1e31f, -3e38f})
    out.push_back({"one intensity " + std::to_string(bad) + ", gamma-ref 0.3", [bad] {
                     RangeImage im = smooth_image(8, 64, 0.3f);
                     im.intensity[70] = bad;
                     return im;
                   },
                   cells(4, 16, 0.3), FrameStatus::non_finite, nullptr});
  // 3. Compensated sums: one intensity of 2^24 among 0.9s in a 128 x 128 cell averages
  //    1024.89994; float sums without compensation give 1024.0.
  out.push_back({"128x128 cell, one intensity 2^24", [] {
                   RangeImage im = smooth_image(128, 128, 0.9f);
                   im.intensity[777] = 16777216.0f;
                   return im;
                 },
                 cells(128, 128, 0.3), FrameStatus::ok, [](const FrameScore& f) {
                   EXPECT_NEAR(f.mean_intensity[0], (16777216.0 + 16383 * double(0.9f)) / 16384, 1e-9);
                 }});
  // 4. Ranges outside [kMinRange, kMaxRange] are no return in every backend.
  out.push_back({"ranges 1e20 to 1e30 m in one cell", [] {
                   RangeImage im = smooth_image(8, 64);
                   for (int u = 0; u < 4; ++u)
                     for (int v = 0; v < 16; ++v)
                       im.range[static_cast<std::size_t>(u) * 64 + v] =
                           1e20f * std::pow(10.0f, 10.0f * float(u * 16 + v) / 63.0f);
                   return im;
                 },
                 cells(4, 16), FrameStatus::ok, [](const FrameScore& f) {
                   EXPECT_EQ(f.n[0], 0);
                   EXPECT_EQ(f.n[1], 64);
                 }});
  out.push_back({"ranges 1e-30 and 1e-40 m", [] {
                   RangeImage im = smooth_image(8, 64);
                   for (int v = 0; v < 16; ++v) {
                     im.range[static_cast<std::size_t>(v)] = v % 2 ? 1e-30f : 1e-40f;
                     im.range[static_cast<std::size_t>(64 + v)] = 1e-30f * float(v + 1);
                   }
                   for (int u = 2; u < 4; ++u)
                     for (int v = 0; v < 16; ++v) im.range[static_cast<std::size_t>(u) * 64 + v] = 0.0f;
                   return im;
                 },
                 cells(4, 16), FrameStatus::ok, [](const FrameScore& f) { EXPECT_EQ(f.n[0], 0); }});
  out.push_back({"every range beyond the band", [] {
                   RangeImage im = smooth_image(4, 32);
                   for (std::size_t i = 0; i < im.range.size(); ++i)
                     im.range[i] = i % 3 == 0 ? 1e20f : i % 3 == 1 ? 5e-4f : std::nextafter(kMaxRange, kInf);
                   return im;
                 },
                 cells(4, 16), FrameStatus::no_returns, nullptr});
  out.push_back({"ranges on the band's edges", [] {
                   RangeImage im = smooth_image(4, 32);
                   for (std::size_t i = 0; i < im.range.size(); ++i)
                     im.range[i] = i % 4 == 0 ? kMinRange : i % 4 == 1 ? kMaxRange : i % 4 == 2 ? 1.0f : 0.0f;
                   return im;
                 },
                 cells(4, 16), FrameStatus::ok, [](const FrameScore& f) {
                   EXPECT_EQ(f.n[0], 48);  // every pixel but the 0s
                 }});
  out.push_back({"NaN, infinite, negative and -0 ranges", [] {
                   RangeImage im = smooth_image(4, 32);
                   const float bad[] = {kNaN, kInf, -kInf, -5.0f, -0.0f};
                   for (std::size_t i = 0; i < im.range.size(); i += 2) im.range[i] = bad[(i / 2) % 5];
                   return im;
                 },
                 cells(4, 16), FrameStatus::ok, [](const FrameScore& f) { EXPECT_EQ(f.n[0], 32); }});
  // 2. Tall cells, at and beyond the lane kernels' loop budget. 8192 x 2 looped 2 x 8192 x 4
  //    times in rows x columns (one past lavapipe's 65,535): I came back as 8.00, not 6.46.
  out.push_back({"8192x2 cells", [] { return sparse_image(8192, 4, 7); }, cells(8192, 2, 0.3),
                 FrameStatus::ok, nullptr});
  // The audit's own case: 16384 x 2 with one 16384 x 1 cell per column gave I = 23.9 on
  //    Vulkan against 4.84 from the reference.
  out.push_back({"16384x1 cells", [] { return sparse_image(16384, 2, 5); }, cells(16384, 1, 0.3),
                 FrameStatus::ok, nullptr});
  out.push_back({"2x8200 cell: beyond the lane kernels", [] { return sparse_image(2, 8200, 5); },
                 cells(2, 8200, 0.3), FrameStatus::ok, nullptr});
  // A cell whose workgroup kernels would loop past the budget too: refused on lavapipe.
  out.push_back({"4096x1024 cell: beyond every kernel on lavapipe",
                 [] { return smooth_image(4096, 1024); }, cells(4096, 1024), FrameStatus::ok,
                 nullptr, false, "exceeds this device's per-invocation loop budget"});
  return out;
}

class BackendsAgree : public ::testing::TestWithParam<std::string> {};

TEST_P(BackendsAgree, CraftedCases) {
  const std::string backend = GetParam();
  auto log = std::make_shared<ValidationLog>();
  {
    auto scorer = test::make_checked_scorer(parse_backend(backend).value(), log);
    ASSERT_TRUE(scorer);
    auto reference = make_reference_scorer();
    for (const Case& c : cases()) {
      SCOPED_TRACE(c.name);
      const RangeImage image = c.image();
      if (!c.vulkan_refuses.empty() && backend == "vulkan") {
        auto got = scorer->score(image, c.config);
        ASSERT_FALSE(got.ok());
        EXPECT_NE(got.error().message.find(c.vulkan_refuses), std::string::npos)
            << got.error().message;
        EXPECT_NE(got.error().message.find("use --backend cpu"), std::string::npos);
        EXPECT_EQ(got.error().message.find('\n'), std::string::npos);
        continue;
      }
      if (!c.host_backends) continue;
      auto want = reference->score(image, c.config);
      ASSERT_TRUE(want.ok()) << want.error().message;
      EXPECT_EQ(want->status, c.reference_status);
      if (c.check_reference) c.check_reference(*want);
      auto got = scorer->score(image, c.config);
      ASSERT_TRUE(got.ok()) << got.error().message;
      for (const Disagreement& d : disagreements(*want, *got, c.config))
        ADD_FAILURE() << backend << " vs reference: " << d.what;
    }
  }
  test::expect_no_validation_messages(*log);
}

INSTANTIATE_TEST_SUITE_P(Backends, BackendsAgree, ::testing::Values("reference", "cpu", "vulkan"),
                         [](const auto& info) { return info.param; });

// The workgroup kernels (force_workgroup_kernels) on the cases they take anyway past the lane
// limit, and on the NaN and compensation cases, which they compute with their own sums.
TEST(BackendsAgree, VulkanWorkgroupKernels) {
  auto log = std::make_shared<ValidationLog>();
  {
    ScorerOptions options;
    options.validation = log;
    VulkanTuning tuning;
    tuning.force_workgroup_kernels = true;
    auto scorer = make_vulkan_scorer(options, tuning);
    ASSERT_TRUE(scorer.ok()) << scorer.error().message;
    auto reference = make_reference_scorer();
    for (const Case& c : cases()) {
      if (!c.host_backends) continue;
      SCOPED_TRACE(c.name);
      const RangeImage image = c.image();
      if (image.geometry.pixels() > 10000) continue;  // the big cases: the default path's
      auto want = reference->score(image, c.config);
      auto got = (*scorer)->score(image, c.config);
      ASSERT_TRUE(want.ok() && got.ok());
      for (const Disagreement& d : disagreements(*want, *got, c.config))
        ADD_FAILURE() << "vulkan workgroup kernels vs reference: " << d.what;
    }
  }
  test::expect_no_validation_messages(*log);
}

// The issue's own frame: KITTI 000000 with ten intensities NaN, hdl64, gamma-ref 0.3.
TEST(BackendsAgree, KittiFrameWithNaNIntensities) {
  LIDARQ_REQUIRE_DATA();
  auto cloud = read_bin(test::data_path("kitti_hdl64/000000.bin"), BinFields::xyzi);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  for (std::size_t k = 0; k < 10; ++k) cloud->intensity[k * 9973 % cloud->size()] = kNaN;
  auto hdl64 = sensor_preset("hdl64");
  ASSERT_TRUE(hdl64.ok()) << hdl64.error().message;
  auto image = project(*cloud, hdl64->geometry);
  ASSERT_TRUE(image.ok()) << image.error().message;
  MetricConfig config = cells(hdl64->cell_rows, hdl64->cell_cols, 0.3);
  auto log = std::make_shared<ValidationLog>();
  {
    for (const char* backend : {"reference", "cpu", "vulkan"}) {
      auto scorer = test::make_checked_scorer(parse_backend(backend).value(), log);
      ASSERT_TRUE(scorer);
      auto got = scorer->score(*image, config);
      ASSERT_TRUE(got.ok()) << got.error().message;
      EXPECT_EQ(got->status, FrameStatus::non_finite) << backend;
      EXPECT_FALSE(got->score.has_value()) << backend;
    }
  }
  test::expect_no_validation_messages(*log);
}

// The same frame through the CLI: `score` says non_finite on every backend, and `validate`
// passes it (both sides non-finite; it used to fail on "status ok vs non_finite") and reports
// no cell whose state differs.
TEST(BackendsAgree, ValidateComparesCellStates) {
  LIDARQ_REQUIRE_DATA();
  auto cloud = read_bin(test::data_path("kitti_hdl64/000000.bin"), BinFields::xyzi);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  for (std::size_t k = 0; k < 10; ++k) cloud->intensity[k * 9973 % cloud->size()] = kNaN;
  const std::string path = test::fixture("kitti_nan_intensity.bin");
  ASSERT_TRUE(write_bin(path, *cloud, BinFields::xyzi).ok());
  for (const char* backend : {"reference", "cpu", "vulkan"}) {
    auto r = test::run_cli(std::string("score --backend ") + backend +
                           " --sensor hdl64 --gamma-ref 0.3 '" + path + "'");
    EXPECT_NE(r.out.find("\"non_finite\""), std::string::npos) << backend << ": " << r.out << r.err;
  }
  auto v = test::run_cli("validate --sensor hdl64 --gamma-ref 0.3 '" + path + "'");
  EXPECT_EQ(v.exit_code, 0) << v.out << v.err;
  EXPECT_NE(v.out.find("PASS: 1 of 1 frames"), std::string::npos) << v.out;
  EXPECT_EQ(v.out.find("differ in state"), std::string::npos) << v.out;
  auto j = test::run_cli("validate --json --sensor hdl64 --gamma-ref 0.3 '" + path + "'");
  EXPECT_NE(j.out.find("\"status_mismatches\": 0"), std::string::npos) << j.out;
}

// Projection counts a point whose range lies outside the band as invalid, and keeps the
// band's edges.
TEST(BackendsAgree, ProjectionDropsRangesOutsideTheBand) {
  ImageGeometry g;
  g.rows = 4;
  g.cols = 8;
  PointCloud pc;
  pc.push_back(5e-4f, 0, 0, 1);   // 0.5 mm
  pc.push_back(2e5f, 0, 0, 1);    // 200 km
  pc.push_back(1e20f, 0, 0, 1);
  pc.push_back(0, 1e-3f, 0, 1);   // on the band's lower edge: a return
  pc.push_back(0, -1e5f, 0, 1);   // on the upper edge
  ProjectionStats s;
  auto im = project(pc, g, &s);
  ASSERT_TRUE(im.ok()) << im.error().message;
  EXPECT_EQ(s.invalid, 3u);
  EXPECT_EQ(s.points_used, 2u);
}

DeviceInfo lavapipe_like(const std::string& driver) {
  DeviceInfo d;
  d.name = driver == "llvmpipe" ? "llvmpipe (LLVM 15.0.6, 256 bits)" : "Some GPU";
  d.driver_name = driver;
  d.subgroup_size = 8;
  d.max_shared_memory = 32768;
  d.max_workgroup_invocations = 1024;
  d.max_workgroup_size = {1024, 1024, 64};
  d.max_workgroup_count = {65535, 65535, 65535};
  return d;
}

// The plan counts every kernel's loop trips against the budget: lane kernels for cells up to
// kLaneMaxPixels of any shape (their flat loops), refusal only where no kernel fits, and only
// on lavapipe.
TEST(FramePlanLoopBudget, CountsAndRefusesOnlyWhatExceedsIt) {
  const DeviceInfo lvp = lavapipe_like("llvmpipe"), gpu = lavapipe_like("nvidia");
  EXPECT_EQ(vk::loop_budget(lvp), 65535u);
  EXPECT_EQ(vk::loop_budget(gpu), std::numeric_limits<uint64_t>::max());
  auto plan = [&](int rows, int cols, int a, int b, const DeviceInfo& d) {
    ImageGeometry g;
    g.rows = rows;
    g.cols = cols;
    return vk::plan_frame(g, cells(a, b), d);
  };
  // 16384 x 1: 16384 pixels, the lane kernels' limit; their flat loops make 2 x 16385 trips.
  const vk::FramePlan tall = plan(16384, 2, 16384, 1, lvp);
  EXPECT_TRUE(tall.lanes);
  EXPECT_EQ(tall.loop_iterations, 2u * 16385u);
  EXPECT_STREQ(tall.loop_kernel, "cell_stats_lanes");
  EXPECT_TRUE(vk::check_loop_budget(tall, lvp).ok());
  // One column more: past the lanes, the workgroup kernels take it.
  const vk::FramePlan wide = plan(2, 16400, 2, 8200, lvp);
  EXPECT_FALSE(wide.lanes);
  EXPECT_TRUE(vk::check_loop_budget(wide, lvp).ok());
  // 2^22 pixels: cell_finish would sum 2^22 / 256 x 2^22 / 4096 / 256 = 65536 partials a lane.
  const vk::FramePlan huge = plan(4096, 1024, 4096, 1024, lvp);
  EXPECT_GT(huge.loop_iterations, 65535u);
  auto refused = vk::check_loop_budget(huge, lvp);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("cell of 4096 rows"), std::string::npos)
      << refused.error().message;
  EXPECT_TRUE(vk::check_loop_budget(plan(4096, 1024, 4096, 1024, gpu), gpu).ok());
  // Half of it fits.
  EXPECT_TRUE(vk::check_loop_budget(plan(2048, 1024, 2048, 1024, lvp), lvp).ok());
  // 2^24 cells of one pixel: frame_score would loop 65536 times.
  const vk::FramePlan many = plan(4096, 4096, 1, 1, lvp);
  auto too_many = vk::check_loop_budget(many, lvp);
  ASSERT_FALSE(too_many.ok());
  EXPECT_NE(too_many.error().message.find("frame of 16777216 cells"), std::string::npos)
      << too_many.error().message;
}

// The lane and tiled kernels read the inputs through the texel views only where they hold
// every input float (ranges, intensities, row angles); beyond them, and without float texel
// buffers, through the storage buffer.
TEST(FramePlanTexelInputs, OnlyWhereTheViewHoldsEveryInput) {
  DeviceInfo d = lavapipe_like("llvmpipe");
  d.float_texel_buffers = true;
  ImageGeometry g;
  g.rows = 64;
  g.cols = 2048;
  const uint64_t floats = 2 * 64 * 2048 + 64;
  d.max_texel_buffer_elements = static_cast<uint32_t>(floats);
  EXPECT_TRUE(vk::plan_frame(g, cells(8, 64), d).texel_inputs);
  // Segments four floats a fetch only where no segment reads past its cell.
  EXPECT_TRUE(vk::plan_frame(g, cells(8, 64), d).quad_segments);
  EXPECT_FALSE(vk::plan_frame(g, cells(8, 8), d).quad_segments);
  EXPECT_TRUE(vk::plan_frame(g, cells(8, 8), d).texel_inputs);
  EXPECT_FALSE(vk::plan_frame(g, cells(8, 64), d, 2).texel_inputs);
  d.max_texel_buffer_elements = static_cast<uint32_t>(floats - 1);
  EXPECT_FALSE(vk::plan_frame(g, cells(8, 64), d).texel_inputs);
  d.max_texel_buffer_elements = 1u << 27;
  d.float_texel_buffers = false;
  EXPECT_FALSE(vk::plan_frame(g, cells(8, 64), d).texel_inputs);
}

// A 16384 x 1 cell on the cpu backend keeps a-sized tables (not a x a: 2 GiB) and no matrix
// or row sums (its pairs are visited directly), and scores like the reference.
TEST(CpuBandWeights, TallCellsKeepLinearTables) {
  ImageGeometry g;
  g.rows = 16384;
  g.cols = 2;
  cpu::ThreadPool pool(2);
  cpu::WeightCache cache;
  const auto& bands = cache.bands(g, cells(16384, 1), pool);
  ASSERT_EQ(bands.size(), 1u);
  EXPECT_EQ(bands[0]->row_angle.size(), 16384u);
  EXPECT_EQ(bands[0]->col_sq.size(), 1u);
  EXPECT_FALSE(bands[0]->has_matrix());
  EXPECT_TRUE(bands[0]->row_sum.empty());
  // The weight between rows 0 and 16383, as the reference computes it.
  const double del = g.row_angle(0) - g.row_angle(16383);
  EXPECT_EQ(bands[0]->weight(0, 0, 16383, 0), 1.0 / (0.0 + del * del));
  // Small cells still get the GEMM's tables.
  ImageGeometry small;
  small.rows = 8;
  small.cols = 128;
  const auto& small_bands = cache.bands(small, cells(4, 64), pool);
  EXPECT_TRUE(small_bands[0]->has_matrix());
  EXPECT_EQ(small_bands[0]->row_sum.size(), 256u);
}

TEST(CpuBandWeights, TallCellScoresLikeTheReference) {
  const RangeImage image = sparse_image(16384, 2, 5);
  const MetricConfig config = cells(16384, 1);
  auto want = make_reference_scorer()->score(image, config);
  auto cpu = test::make_checked_scorer(Backend::cpu, nullptr);
  ASSERT_TRUE(cpu);
  auto got = cpu->score(image, config);
  ASSERT_TRUE(want.ok() && got.ok());
  for (const Disagreement& d : disagreements(*want, *got, config)) ADD_FAILURE() << d.what;
}

// The cpu scorer's band GEMM (cpu/lower_product.hpp) is y = strictly_lower(w) z, whatever the
// column count: within its plan, past it (a larger blocking), after a change of matrix size.
TEST(CpuLowerProduct, IsTheStrictlyLowerProductForAnyColumnCount) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  cpu::LowerProduct product(16);
  for (const auto& [p, columns] : std::vector<std::pair<int, int>>{{96, 1}, {96, 16}, {96, 40}, {96, 3}, {1024, 20}}) {
    SCOPED_TRACE(::testing::Message() << p << " x " << columns);
    Eigen::MatrixXf w(p, p);
    for (int j = 0; j < p; ++j)
      for (int i = 0; i < p; ++i) w(i, j) = u(rng);
    std::vector<float> z(static_cast<std::size_t>(p) * columns), y(z.size(), 123.0f);
    for (float& v : z) v = u(rng);
    product.run(w, z.data(), y.data(), columns);
    double worst = 0;
    for (int c = 0; c < columns; ++c)
      for (int i = 0; i < p; ++i) {
        double want = 0, scale = 0;  // only the rows below the diagonal count
        for (int j = 0; j < i; ++j) {
          const double t = static_cast<double>(w(i, j)) * z[static_cast<std::size_t>(c) * p + j];
          want += t;
          scale += std::abs(t);
        }
        const double got = y[static_cast<std::size_t>(c) * p + i];
        worst = std::max(worst, std::abs(got - want) / std::max(1.0, scale));
      }
    EXPECT_LT(worst, 1e-5);
  }
}

}  // namespace
}  // namespace lidarq
