// The device projection (VulkanScorer::start_points, project_on_device) against the host's
// lidarq::Projector, pixel for pixel (range and intensity) and statistic for statistic: on
// every real frame, on points placed on pixel, field-of-view and beam-table edges and on the
// seam, on duplicates (ties), and through the scorer (the score of the device-built image is
// the score of the host's image). Every scorer runs under the validation layer.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <variant>
#include <vector>

#include "lidarq/io.hpp"
#include "lidarq/projector.hpp"
#include "lidarq/sensors.hpp"
#include "lidarq/validation_log.hpp"
#include "support/projection_points.hpp"
#include "support/test_env.hpp"
#include "vulkan/vulkan_scorer.hpp"

namespace lidarq {
namespace {

// Runs `body` on a Vulkan scorer under the validation layer (staged buffers when asked), then
// fails the test on any message, the teardown's included.
template <class Body>
void with_scorer(bool staged, Body body) {
  auto log = std::make_shared<ValidationLog>();
  {
    ScorerOptions options;
    options.validation = log;
    VulkanTuning tuning;
    tuning.force_staging = staged;
    auto scorer = make_vulkan_scorer(options, tuning);
    ASSERT_TRUE(scorer.ok()) << "make_vulkan_scorer: " << scorer.error().message;
    if (!(*scorer)->device_info().shader_float64)
      GTEST_SKIP() << (*scorer)->device() << " has no shaderFloat64: the host projects there";
    body(**scorer);
  }
  test::expect_no_validation_messages(*log);
}

// The device's image and statistics equal the host Projector's, bit for bit.
void expect_same_as_host(VulkanScorer& scorer, const PointCloud& cloud, const ImageGeometry& g,
                         const std::string& what) {
  Projector host(1);
  RangeImage want;
  ProjectionStats want_stats, got_stats;
  ASSERT_TRUE(host.project(cloud, g, nullptr, want, &want_stats)) << what;
  auto got = scorer.project_on_device(cloud, g, &got_stats);
  ASSERT_TRUE(got) << what << ": " << got.error().message;
  std::size_t wrong = 0;
  for (std::size_t p = 0; p < want.range.size(); ++p) {
    const bool same = got->range[p] == want.range[p] && got->intensity[p] == want.intensity[p];
    if (!same && wrong++ < 3)
      ADD_FAILURE() << what << ": pixel " << p << " device (" << got->range[p] << ", "
                    << got->intensity[p] << ") host (" << want.range[p] << ", "
                    << want.intensity[p] << ")";
  }
  EXPECT_EQ(wrong, 0u) << what;
  EXPECT_EQ(got_stats.points_in, want_stats.points_in) << what;
  EXPECT_EQ(got_stats.points_used, want_stats.points_used) << what;
  EXPECT_EQ(got_stats.out_of_fov, want_stats.out_of_fov) << what;
  EXPECT_EQ(got_stats.invalid, want_stats.invalid) << what;
  EXPECT_EQ(got_stats.pixels_filled, want_stats.pixels_filled) << what;
}

// Equal values, NaN equal to NaN (an empty cell's I and mean intensity).
bool same_values(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!(a[i] == b[i] || (std::isnan(a[i]) && std::isnan(b[i])))) return false;
  return true;
}

PointCloud cloud_of(const std::string& path) {
  auto frame = read_frame(path);
  EXPECT_TRUE(frame) << path;
  if (!frame) return {};
  return std::get<PointCloud>(std::move(*frame));
}

TEST(DeviceProjection, EveryRealFrameIsTheHostsImage) {
  LIDARQ_REQUIRE_DATA();
  const auto frames = test::real_frames();
  ASSERT_GE(frames.size(), 9u);
  // hdl64 (a beam table) on every frame, a uniform grid (os1-64) and the narrow forward grid
  // on the first of each folder, to keep the test short.
  auto hdl64 = sensor_preset("hdl64"), os1 = sensor_preset("os1-64"),
       forward = sensor_preset("forward-120x25");
  ASSERT_TRUE(hdl64 && os1 && forward);
  with_scorer(false, [&](VulkanScorer& scorer) {
    std::string last_dir;
    for (const std::string& path : frames) {
      const PointCloud cloud = cloud_of(path);
      expect_same_as_host(scorer, cloud, hdl64->geometry, path + " as hdl64");
      // The device decides all but a few points (~0.2 % on KITTI; 3.5 % of the WADS frame,
      // where the host's own fast path recomputes 3.1 %): the host's 16-byte decisions are
      // for under 5 % of the points.
      EXPECT_LT(scorer.last_transfer_bytes().upload, cloud.size() * (16 + 16 / 20.0) + 1024)
          << path;
      const std::string dir = path.substr(0, path.rfind('/'));
      if (dir == last_dir) continue;
      last_dir = dir;
      expect_same_as_host(scorer, cloud, os1->geometry, path + " as os1-64");
      expect_same_as_host(scorer, cloud, forward->geometry, path + " as forward-120x25");
    }
  });
}

TEST(DeviceProjection, PointsOnEdgesAndTheSeamGoToTheHost) {
  with_scorer(false, [&](VulkanScorer& scorer) {
    for (const std::string& name : sensor_names()) {
      auto preset = sensor_preset(name);
      ASSERT_TRUE(preset);
      const PointCloud cloud = test::points_on_edges(preset->geometry);
      expect_same_as_host(scorer, cloud, preset->geometry, name);
      // Uploaded: the points, and a 16-byte decision for each point the host decided.
      const uint64_t points = cloud.size() * 4 * sizeof(float);
      EXPECT_GT(scorer.last_transfer_bytes().upload, points + 16 * (cloud.size() / 20))
          << name << ": the edges were decided on the device";
    }
    // A narrow field of view whose edges are not floats, and a full circle from 0 to 360.
    ImageGeometry g;
    g.rows = 40;
    g.cols = 777;
    g.el_max_deg = 7.3;
    g.el_min_deg = -21.1;
    g.az_min_deg = -40.3;
    g.az_max_deg = 39.4;
    expect_same_as_host(scorer, test::points_on_edges(g), g, "narrow");
    g.az_min_deg = 0.0;
    g.az_max_deg = 360.0;
    expect_same_as_host(scorer, test::points_on_edges(g), g, "0..360");
  });
}

// Duplicates at one range with other intensities, invalid points and a cloud without
// intensities: the first of the nearest wins, as on the host, whatever order the device's
// atomics run in.
TEST(DeviceProjection, TiesGoToTheFirstPointAndStagedBuffersAgree) {
  auto preset = sensor_preset("hdl64");
  ASSERT_TRUE(preset);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> xy(-40.0f, 40.0f), zz(-3.0f, 1.0f);
  PointCloud cloud;
  for (int i = 0; i < 30000; ++i) cloud.push_back(xy(rng), xy(rng), zz(rng), 1.0f);
  const std::size_t half = cloud.size();
  for (std::size_t i = 0; i < half; ++i) cloud.push_back(cloud.x[i], cloud.y[i], cloud.z[i], 2.0f);
  cloud.push_back(NAN, 1.0f, 1.0f, 3.0f);
  cloud.push_back(0.0f, 0.0f, 0.0f, 3.0f);
  cloud.push_back(1e6f, 0.0f, 0.0f, 3.0f);
  for (bool staged : {false, true}) {
    with_scorer(staged, [&](VulkanScorer& scorer) {
      const std::string what = staged ? "staged" : "mapped";
      expect_same_as_host(scorer, cloud, preset->geometry, what);
      auto image = scorer.project_on_device(cloud, preset->geometry);
      ASSERT_TRUE(image);
      for (std::size_t p = 0; p < image->range.size(); ++p)
        if (image->range[p] > 0) ASSERT_EQ(image->intensity[p], 1.0f) << what << " pixel " << p;
      PointCloud bare = cloud;
      bare.intensity.clear();
      expect_same_as_host(scorer, bare, preset->geometry, what + ", no intensities");
      expect_same_as_host(scorer, PointCloud{}, preset->geometry, what + ", no points");
    });
  }
}

// start_points scores the image the host would have built: the same score, cells and all,
// with two frames in flight; a steady stream allocates no device buffer.
TEST(DeviceProjection, ScoresTheHostsImageWithTwoFramesInFlight) {
  LIDARQ_REQUIRE_DATA();
  const auto frames = test::real_frames();
  ASSERT_GE(frames.size(), 3u);
  auto preset = sensor_preset("hdl64");
  ASSERT_TRUE(preset);
  const ImageGeometry& g = preset->geometry;
  const MetricConfig config = test::cells_of(preset->cell_rows, preset->cell_cols);
  with_scorer(false, [&](VulkanScorer& scorer) {
    std::vector<PointCloud> clouds;
    for (int f = 0; f < 3; ++f) clouds.push_back(cloud_of(frames[static_cast<std::size_t>(f)]));
    std::vector<FrameScore> want;
    std::vector<ProjectionStats> want_stats(clouds.size());
    Projector host(1);
    for (std::size_t f = 0; f < clouds.size(); ++f) {
      RangeImage image;
      ASSERT_TRUE(host.project(clouds[f], g, nullptr, image, &want_stats[f]));
      auto s = scorer.score(image, config);
      ASSERT_TRUE(s) << s.error().message;
      want.push_back(*s);
    }
    int allocations = -1;
    for (int round = 0; round < 2; ++round) {
      auto t0 = scorer.start_points(clouds[0], g, config);
      ASSERT_TRUE(t0) << t0.error().message;
      for (std::size_t f = 1; f <= clouds.size(); ++f) {
        std::optional<Ticket> next;
        if (f < clouds.size()) {
          auto t = scorer.start_points(clouds[f], g, config);
          ASSERT_TRUE(t) << t.error().message;
          next = *t;
        }
        auto got = scorer.collect(*t0);
        ASSERT_TRUE(got) << got.error().message;
        const FrameScore& w = want[f - 1];
        EXPECT_EQ(got->score, w.score) << "frame " << f - 1;
        EXPECT_EQ(got->n, w.n) << "frame " << f - 1;
        EXPECT_TRUE(same_values(got->moran, w.moran)) << "frame " << f - 1;
        EXPECT_TRUE(same_values(got->multiplier, w.multiplier)) << "frame " << f - 1;
        EXPECT_TRUE(same_values(got->mean_intensity, w.mean_intensity)) << "frame " << f - 1;
        auto stats = scorer.last_projection_stats();
        ASSERT_TRUE(stats);
        EXPECT_EQ(stats->pixels_filled, want_stats[f - 1].pixels_filled);
        EXPECT_EQ(stats->points_used, want_stats[f - 1].points_used);
        // The points once, a few host decisions and the row angles: not the image.
        EXPECT_LT(scorer.last_transfer_bytes().upload, clouds[f - 1].size() * 17 + 4096);
        if (next) t0 = *next;
      }
      if (round == 0) allocations = scorer.buffer_allocations();
    }
    EXPECT_EQ(scorer.buffer_allocations(), allocations) << "the second round allocated";
    // A frame scored from an image afterwards carries no projection statistics.
    RangeImage image;
    ASSERT_TRUE(host.project(clouds[0], g, nullptr, image));
    ASSERT_TRUE(scorer.score(image, config));
  });
}

TEST(DeviceProjection, RefusesACloudBeyondTheDevicesBuffersClearly) {
  with_scorer(false, [&](VulkanScorer& scorer) {
    const uint64_t limit = scorer.device_info().max_storage_buffer_range;
    const std::size_t n = limit / 16 + 1;
    if (n > 40'000'000) GTEST_SKIP() << "a buffer limit of " << limit << " bytes";
    PointCloud cloud;
    cloud.x.assign(n, 1.0f);
    cloud.y = cloud.z = cloud.intensity = cloud.x;
    auto preset = sensor_preset("hdl64");
    ASSERT_TRUE(preset);
    auto t = scorer.start_points(cloud, preset->geometry, test::cells_of(preset->cell_rows, preset->cell_cols));
    ASSERT_FALSE(t);
    EXPECT_EQ(t.error().code, Errc::unsupported);
    EXPECT_NE(t.error().message.find(std::to_string(n) + " points"), std::string::npos)
        << t.error().message;
    // And the scorer goes on.
    auto small = test::points_on_edges(preset->geometry);
    expect_same_as_host(scorer, small, preset->geometry, "after a refusal");
  });
}

}  // namespace
}  // namespace lidarq
