// The fast projection (lidarq/projector.hpp) against its double-precision definition
// (core/project_points.hpp): point for point on every real frame under every sensor preset,
// on points placed on pixel edges, with ties, and on any thread count.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/fast_projection.hpp"
#include "core/project_points.hpp"
#include "lidarq/io.hpp"
#include "lidarq/projector.hpp"
#include "lidarq/sensors.hpp"
#include "support/projection_points.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

using detail::exact_pixel;
using test::points_on_edges;
using test::real_frames;
using detail::FastProjection;

// The definition's code of every point, next to the fast path's, and the first that differs.
void expect_same_codes(const PointCloud& cloud, const ImageGeometry& g, const RingMapping* rings,
                       const std::string& what) {
  const std::size_t n = cloud.size();
  std::vector<int32_t> code(n);
  std::vector<float> range(n), az(n), el(n);
  FastProjection fast(g, rings);
  fast.classify(cloud, 0, n, code.data(), range.data(), az.data(), el.data());
  auto row_of = [&](std::size_t i, double e) {
    if (!rings) return detail::row_of_elevation(e, g);
    const std::size_t ring = cloud.ring[i];
    if (ring >= rings->ring_to_row.size()) return detail::kInvalid;
    return rings->ring_to_row[ring] < 0 ? detail::kOutOfFov : rings->ring_to_row[ring];
  };
  std::size_t wrong = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto want = exact_pixel(cloud, i, g, row_of);
    if (code[i] != want.code || (want.code >= 0 && range[i] != want.range)) {
      if (wrong++ < 3)
        ADD_FAILURE() << what << ": point " << i << " (" << cloud.x[i] << ", " << cloud.y[i]
                      << ", " << cloud.z[i] << ") fast " << code[i] << " definition "
                      << want.code;
    }
  }
  EXPECT_EQ(wrong, 0u) << what;
}

// The image and statistics of the Projector equal the reference projection's, bit for bit.
void expect_same_image(const PointCloud& cloud, const ImageGeometry& g, const RingMapping* rings,
                       Projector& projector, const std::string& what) {
  ProjectionStats want_stats, got_stats;
  auto want = detail::project_reference(cloud, g, rings, &want_stats);
  ASSERT_TRUE(want) << what << ": " << want.error().message;
  RangeImage got;
  ASSERT_TRUE(projector.project(cloud, g, rings, got, &got_stats)) << what;
  EXPECT_EQ(got.range, want->range) << what;
  EXPECT_EQ(got.intensity, want->intensity) << what;
  EXPECT_EQ(got_stats.points_used, want_stats.points_used) << what;
  EXPECT_EQ(got_stats.out_of_fov, want_stats.out_of_fov) << what;
  EXPECT_EQ(got_stats.invalid, want_stats.invalid) << what;
  EXPECT_EQ(got_stats.pixels_filled, want_stats.pixels_filled) << what;
}

TEST(FastProjection, AngleErrorStaysWithinHalfTheMargin) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  std::uniform_real_distribution<float> decade(-3.0f, 5.0f);
  const std::size_t n = 400000;
  std::vector<float> x(n), y(n), z(n), az(n), el(n);
  for (std::size_t i = 0; i < n; ++i) {
    const float s = std::pow(10.0f, decade(rng));
    x[i] = unit(rng) * s;
    y[i] = unit(rng) * s;
    z[i] = unit(rng) * s * (i % 3 == 0 ? 0.01f : 1.0f);
    if (i % 7 == 0) y[i] = x[i] * (i % 2 ? 1.0f : -1.0f);  // on a diagonal: the octant swap
    if (i % 11 == 0) x[i] = 0.0f;                            // on an axis
  }
  detail::fast_angles(x.data(), y.data(), z.data(), n, az.data(), el.data());
  double worst = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (x[i] == 0 && y[i] == 0) continue;
    const double deg = 180.0 / std::numbers::pi;
    const double a = std::atan2(double{y[i]}, double{x[i]}) * deg;
    const double e = std::atan2(double{z[i]}, std::hypot(double{x[i]}, double{y[i]})) * deg;
    worst = std::max({worst, std::abs(az[i] * deg - a), std::abs(el[i] * deg - e)});
  }
  EXPECT_LT(worst, detail::kAngleMarginDeg / 2);
}

TEST(FastProjection, EveryRealFramePointForPointUnderEveryPreset) {
  LIDARQ_REQUIRE_DATA();
  const auto frames = real_frames();
  ASSERT_GE(frames.size(), 9u);
  Projector projector(2);
  for (const std::string& path : frames) {
    bool rings_imaged = false;
    auto frame = read_frame(path);
    ASSERT_TRUE(frame) << path;
    const auto& cloud = std::get<PointCloud>(*frame);
    // Every preset on the KITTI, nuScenes and WADS frames; the 21 RADIATE frames (one sensor)
    // under their own preset, hdl64's table and the narrow forward grid, to keep the test short.
    const bool radiate = path.find("radiate") != std::string::npos;
    for (const std::string& name : sensor_names()) {
      if (radiate && name != "hdl32" && name != "hdl64" && name != "forward-120x25") continue;
      auto preset = sensor_preset(name);
      ASSERT_TRUE(preset);
      const std::string what = path + " as " + name;
      // Point for point under every preset; the whole image (nearest-wins, statistics) under
      // the first, which is enough for the scatter and keeps the test short.
      const bool image = name == sensor_names().front();
      expect_same_codes(cloud, preset->geometry, nullptr, what);
      if (image) expect_same_image(cloud, preset->geometry, nullptr, projector, what);
      if (cloud.has_ring() && !preset->rings.ring_to_row.empty()) {
        expect_same_codes(cloud, preset->geometry, &preset->rings, what + " by ring");
        if (!rings_imaged)
          expect_same_image(cloud, preset->geometry, &preset->rings, projector, what + " by ring");
        rings_imaged = true;
      }
    }
  }
}

TEST(FastProjection, PointsOnPixelEdgesTakeTheExactPath) {
  Projector projector(2);
  for (const std::string& name : sensor_names()) {
    auto preset = sensor_preset(name);
    ASSERT_TRUE(preset);
    const PointCloud cloud = points_on_edges(preset->geometry);
    expect_same_codes(cloud, preset->geometry, nullptr, name);
    expect_same_image(cloud, preset->geometry, nullptr, projector, name);
    EXPECT_GT(projector.exact_points(), cloud.size() / 20) << name << ": the edges were missed";
  }
  // A narrow field of view whose edges are not floats, and a full circle from 0 to 360.
  ImageGeometry g;
  g.rows = 40;
  g.cols = 777;
  g.el_max_deg = 7.3;
  g.el_min_deg = -21.1;
  g.az_min_deg = -40.3;
  g.az_max_deg = 39.4;
  expect_same_codes(points_on_edges(g), g, nullptr, "narrow");
  g.az_min_deg = 0.0;
  g.az_max_deg = 360.0;
  expect_same_codes(points_on_edges(g), g, nullptr, "0..360");
  // A beam table over a span narrow against its elevations (a review's counterexample to the
  // vector rules' first bound on the bin index): the float bin_low alone is bins off there.
  for (const double span : {0.06, 0.003, 0.0004}) {
    ImageGeometry t;
    t.rows = 2;
    t.cols = 64;
    t.el_max_deg = -80.0 + span / 2;
    t.el_min_deg = -80.0 - span / 2;
    t.row_elevation_deg = {-80.0 + span / 4, -80.0 - span / 4};
    expect_same_codes(points_on_edges(t), t, nullptr, "narrow beam table " + std::to_string(span));
  }
  RingMapping rings = RingMapping::top_down(g.rows);
  PointCloud ringed = points_on_edges(g);
  for (std::size_t i = 0; i < ringed.size(); ++i)
    ringed.ring.push_back(static_cast<uint16_t>(i % 45));  // 40..44: past the table, invalid
  rings.ring_to_row[3] = -1;
  expect_same_codes(ringed, g, &rings, "rings");
  expect_same_image(ringed, g, &rings, projector, "rings");
}

TEST(FastProjection, TiesGoToTheFirstPointOnAnyThreadCount) {
  auto preset = sensor_preset("hdl64");
  ASSERT_TRUE(preset);
  // 100k points, every one repeated with another intensity at the same range: the first of
  // each pair must win, whichever band or chunk its twin falls in.
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> xy(-40.0f, 40.0f), zz(-3.0f, 1.0f);
  PointCloud cloud;
  for (int i = 0; i < 50000; ++i) cloud.push_back(xy(rng), xy(rng), zz(rng), 1.0f);
  const std::size_t half = cloud.size();
  for (std::size_t i = 0; i < half; ++i)
    cloud.push_back(cloud.x[i], cloud.y[i], cloud.z[i], 2.0f);
  for (int threads : {1, 2, 3}) {
    Projector projector(threads);
    expect_same_image(cloud, preset->geometry, nullptr, projector,
                      std::to_string(threads) + " threads");
  }
  auto image = project(cloud, preset->geometry);
  ASSERT_TRUE(image);
  for (std::size_t p = 0; p < image->range.size(); ++p)
    if (image->range[p] > 0) ASSERT_EQ(image->intensity[p], 1.0f) << "pixel " << p;
}

}  // namespace
}  // namespace lidarq
