// Projection: points at known angles land in known pixels; the nearest return wins; edges of
// the field of view, the 360-degree wrap and invalid points are handled as METRIC.md says.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "lidarq/projection.hpp"

namespace lidarq {
namespace {

constexpr double kRad = std::numbers::pi / 180.0;

// A point at range r, azimuth az and elevation el (degrees).
void add_polar(PointCloud& pc, double r, double az, double el, float intensity = 1.0f) {
  pc.push_back(static_cast<float>(r * std::cos(el * kRad) * std::cos(az * kRad)),
               static_cast<float>(r * std::cos(el * kRad) * std::sin(az * kRad)),
               static_cast<float>(r * std::sin(el * kRad)), intensity);
}

ImageGeometry ten_by_36() {  // 1-degree rows from +5 to -5, 10-degree columns
  ImageGeometry g;
  g.rows = 10;
  g.cols = 36;
  g.el_max_deg = 5;
  g.el_min_deg = -5;
  return g;
}

TEST(Projection, KnownAnglesLandInKnownPixels) {
  PointCloud pc;
  add_polar(pc, 10, 175, 4.5);   // top row, first column (az_max = 180 is column 0)
  add_polar(pc, 10, -175, -4.5);  // bottom row, last column
  add_polar(pc, 10, 0.5, 0.5);   // just above the horizon, just left of azimuth 0
  ProjectionStats s;
  auto im = project(pc, ten_by_36(), &s);
  ASSERT_TRUE(im.ok());
  EXPECT_FLOAT_EQ(im->range_at(0, 0), 10.0f);
  EXPECT_FLOAT_EQ(im->range_at(9, 35), 10.0f);
  // col = floor((180 - 0.5) / 360 * 36) = 17; row = floor((5 - 0.5) / 10 * 10) = 4.
  EXPECT_FLOAT_EQ(im->range_at(4, 17), 10.0f);
  EXPECT_EQ(s.points_in, 3u);
  EXPECT_EQ(s.points_used, 3u);
  EXPECT_EQ(s.pixels_filled, 3u);
}

TEST(Projection, NearestWinsAndKeepsItsIntensity) {
  PointCloud pc;
  add_polar(pc, 20, 10.5, 0.5, 3.0f);
  add_polar(pc, 5, 11.0, 0.6, 7.0f);
  add_polar(pc, 30, 11.5, 0.7, 9.0f);
  ProjectionStats s;
  auto im = project(pc, ten_by_36(), &s);
  ASSERT_TRUE(im.ok());
  const int row = 4, col = 16;  // floor((180 - 11) / 10) = 16
  EXPECT_NEAR(im->range_at(row, col), 5.0f, 1e-5);
  EXPECT_EQ(im->intensity_at(row, col), 7.0f);
  EXPECT_EQ(s.points_used, 3u);
  EXPECT_EQ(s.pixels_filled, 1u);
}

TEST(Projection, FieldOfViewEdges) {
  ImageGeometry g = ten_by_36();
  g.az_min_deg = -40;
  g.az_max_deg = 40;
  g.cols = 8;
  PointCloud pc;
  // Just inside the corners, and the centre.
  pc.push_back(1.0f, 0.0f, 0.0f, 1.0f);  // az 0, el 0
  add_polar(pc, 10, 39.999, 4.999);
  add_polar(pc, 10, -39.999, -4.999);
  add_polar(pc, 10, 41, 0);   // outside in azimuth
  add_polar(pc, 10, 0, 5.5);  // outside in elevation
  add_polar(pc, 10, 0, -5.5);
  ProjectionStats s;
  auto im = project(pc, g, &s);
  ASSERT_TRUE(im.ok());
  EXPECT_EQ(s.out_of_fov, 3u);
  EXPECT_EQ(s.points_used, 3u);
  EXPECT_GT(im->range_at(0, 0), 0.0f);
  EXPECT_GT(im->range_at(9, 7), 0.0f);
  EXPECT_GT(im->range_at(5, 4), 0.0f);  // az 0 -> col floor(40/80*8) = 4; el 0 -> row 5
}

TEST(Projection, ExactLowerEdgesLandInTheLastRowAndColumn) {
  ImageGeometry g = ten_by_36();
  g.el_max_deg = 5;
  g.el_min_deg = 0;
  g.az_min_deg = 0;
  g.az_max_deg = 80;
  g.cols = 8;
  PointCloud pc;
  pc.push_back(1.0f, 0.0f, 0.0f, 1.0f);  // el exactly el_min, az exactly az_min
  ProjectionStats s;
  auto im = project(pc, g, &s);
  ASSERT_TRUE(im.ok());
  EXPECT_EQ(s.out_of_fov, 0u);
  EXPECT_GT(im->range_at(9, 7), 0.0f);
}

TEST(Projection, FullCircleWrapsColumnNToZero) {
  PointCloud pc;
  pc.push_back(-1.0f, -0.0f, 0.0f, 1.0f);  // atan2(-0, -1) = -180 degrees: column 36 -> 0
  auto im = project(pc, ten_by_36());
  ASSERT_TRUE(im.ok());
  EXPECT_GT(im->range_at(5, 0), 0.0f);
}

TEST(Projection, OffsetFullCircleWraps) {
  ImageGeometry g = ten_by_36();
  g.az_min_deg = 0;
  g.az_max_deg = 360;
  PointCloud pc;
  add_polar(pc, 10, -5, 0);  // azimuth 355 in [0, 360): col floor(5/10) = 0
  auto im = project(pc, g);
  ASSERT_TRUE(im.ok());
  EXPECT_GT(im->range_at(5, 0), 0.0f);
}

TEST(Projection, InvalidPointsAreDroppedAndCounted) {
  PointCloud pc;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  pc.push_back(0, 0, 0, 1);
  pc.push_back(nan, 1, 1, 1);
  pc.push_back(inf, 1, 1, 1);
  pc.push_back(3e38f, 3e38f, 0, 1);  // finite coordinates, range overflows a float
  pc.push_back(1, 0, 0, 1);
  ProjectionStats s;
  auto im = project(pc, ten_by_36(), &s);
  ASSERT_TRUE(im.ok());
  EXPECT_EQ(s.invalid, 4u);
  EXPECT_EQ(s.points_used, 1u);
}

TEST(Projection, ElevationTablePicksTheNearestBeam) {
  ImageGeometry g = ten_by_36();
  g.rows = 3;
  g.row_elevation_deg = {2.0, 0.0, -4.0};
  PointCloud pc;
  add_polar(pc, 10, 5, 1.2);    // nearer 2 than 0
  add_polar(pc, 11, 15, -1.9);  // nearer 0 than -4
  add_polar(pc, 12, 25, -4.9);  // below the last beam, still in the FOV
  auto im = project(pc, g);
  ASSERT_TRUE(im.ok());
  EXPECT_NEAR(im->range_at(0, 17), 10.0f, 1e-4);
  EXPECT_NEAR(im->range_at(1, 16), 11.0f, 1e-4);
  EXPECT_NEAR(im->range_at(2, 15), 12.0f, 1e-4);
}

TEST(Projection, InvalidGeometryIsAnError) {
  ImageGeometry g = ten_by_36();
  g.el_max_deg = -10;
  EXPECT_FALSE(project(PointCloud{}, g).ok());
}

}  // namespace
}  // namespace lidarq
