// Sensor presets and rows from rings: every preset is a valid geometry its default cell
// divides; the tables are the sensors' (WADS: its file); on real frames a preset's elevation
// table avoids the empty and merged rows of uniform binning, and rows from rings follow the
// beams.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <numeric>
#include <string>
#include <vector>

#include "lidarq/io.hpp"
#include "lidarq/metric.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/sensors.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;

constexpr double kDeg = 180.0 / std::numbers::pi;

using test::fixture;

SensorPreset preset(const std::string& name, int cols = 0) {
  auto p = sensor_preset(name, cols);
  EXPECT_TRUE(p.ok()) << name << ": " << (p.ok() ? "" : p.error().message);
  return p.ok() ? *p : SensorPreset{};
}

// Pixels with a return in each row.
std::vector<int> filled_per_row(const RangeImage& im) {
  std::vector<int> n(static_cast<std::size_t>(im.rows()), 0);
  for (int u = 0; u < im.rows(); ++u)
    for (int v = 0; v < im.cols(); ++v) n[u] += im.range_at(u, v) > 0;
  return n;
}

// Rows with fewer filled pixels than `fraction` of the mean row.
int starved_rows(const std::vector<int>& filled, double fraction) {
  const double mean = std::accumulate(filled.begin(), filled.end(), 0.0) / filled.size();
  return static_cast<int>(std::count_if(filled.begin(), filled.end(),
                                        [&](int n) { return n < fraction * mean; }));
}

double elevation_deg(const PointCloud& c, std::size_t i) {
  return std::atan2(c.z[i], std::hypot(c.x[i], c.y[i])) * kDeg;
}

// ---------------------------------------------------------------- the presets themselves

TEST(Sensors, EveryPresetIsAValidGeometryItsDefaultCellDivides) {
  const auto names = sensor_names();
  ASSERT_EQ(names.size(), 17u);
  for (const auto& name : names) {
    SCOPED_TRACE(name);
    SensorPreset p = preset(name);
    EXPECT_EQ(p.name, name);
    EXPECT_FALSE(p.description.empty());
    const ImageGeometry& g = p.geometry;
    ASSERT_TRUE(validate(g).ok()) << validate(g).error().message;
    MetricConfig cell;
    cell.cell_rows = p.cell_rows;
    cell.cell_cols = p.cell_cols;
    EXPECT_TRUE(validate(cell, g).ok()) << validate(cell, g).error().message;
    EXPECT_GT(p.intensity_max, 0.0);
    if (!g.row_elevation_deg.empty()) {
      ASSERT_EQ(static_cast<int>(g.row_elevation_deg.size()), g.rows);
      for (int u = 1; u < g.rows; ++u) EXPECT_LT(g.row_elevation_deg[u], g.row_elevation_deg[u - 1]) << u;
      EXPECT_LT(g.row_elevation_deg.front(), g.el_max_deg);
      EXPECT_GT(g.row_elevation_deg.back(), g.el_min_deg);
    }
    if (!p.rings.ring_to_row.empty()) {
      EXPECT_TRUE(validate(p.rings, g).ok());
      // A permutation of the rows: every beam has its own row.
      std::vector<int> rows = p.rings.ring_to_row;
      std::sort(rows.begin(), rows.end());
      std::vector<int> all(static_cast<std::size_t>(g.rows));
      std::iota(all.begin(), all.end(), 0);
      EXPECT_EQ(rows, all);
    }
    for (int cols : p.allowed_cols) {
      SensorPreset q = preset(name, cols);
      EXPECT_EQ(q.geometry.cols, cols);
      EXPECT_TRUE(validate(cell, q.geometry).ok()) << cols;
    }
  }
}

TEST(Sensors, UniformPresetsPutEveryBeamOnARowCentre) {
  struct Case {
    const char* name;
    double top, bottom;
    int rows;
  };
  for (const Case& c : {Case{"vlp16", 15.0, -15.0, 16}, Case{"hdl32", 10.6667, -30.6667, 32},
                        Case{"os0-128", 45.0, -45.0, 128}, Case{"os1-64", 22.5, -22.5, 64},
                        Case{"os2-32", 11.25, -11.25, 32}}) {
    SensorPreset p = preset(c.name);
    EXPECT_EQ(p.geometry.rows, c.rows) << c.name;
    EXPECT_TRUE(p.geometry.row_elevation_deg.empty()) << c.name;
    EXPECT_NEAR(p.geometry.row_angle(0), c.top, 1e-3) << c.name;
    EXPECT_NEAR(p.geometry.row_angle(c.rows - 1), c.bottom, 1e-3) << c.name;
  }
  // VLP-32C: the manual's 32 angles (a table, not uniform), 1792 columns, cells of 4 x 64.
  SensorPreset c = preset("vlp32c");
  ASSERT_EQ(c.geometry.row_elevation_deg.size(), 32u);
  EXPECT_DOUBLE_EQ(c.geometry.row_elevation_deg.front(), 15.0);
  EXPECT_DOUBLE_EQ(c.geometry.row_elevation_deg[11], 0.0);
  EXPECT_DOUBLE_EQ(c.geometry.row_elevation_deg.back(), -25.0);
  EXPECT_EQ(c.geometry.cols, 1792);
  EXPECT_EQ(c.cell_rows, 4);
  EXPECT_EQ(c.cell_cols, 64);
  // VLP-16: 2-degree rows, so its field of view is -16..+16.
  EXPECT_DOUBLE_EQ(preset("vlp16").geometry.el_max_deg, 16.0);
  EXPECT_DOUBLE_EQ(preset("vlp16").geometry.el_min_deg, -16.0);
}

TEST(Sensors, ColumnsUnknownNamesAndTheForwardUnit) {
  EXPECT_EQ(preset("os1-128").geometry.cols, 1024);
  EXPECT_EQ(preset("os1-128", 2048).geometry.cols, 2048);
  auto bad = sensor_preset("os1-128", 1000);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().message, "os1-128: the sensor scans 512, 1024, 2048 columns, not 1000");
  EXPECT_EQ(preset("hdl64", 4096).geometry.cols, 4096);  // any count for a spinning Velodyne
  EXPECT_FALSE(sensor_preset("hdl64", -1).ok());
  auto unknown = sensor_preset("hdl65");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().message.find("unknown sensor 'hdl65' (known: vlp16, hdl32, hdl64"),
            std::string::npos)
      << unknown.error().message;

  SensorPreset f = preset("forward-120x25");
  EXPECT_FALSE(f.geometry.full_circle());
  EXPECT_DOUBLE_EQ(f.geometry.az_max_deg - f.geometry.az_min_deg, 120.0);
  EXPECT_DOUBLE_EQ(f.geometry.el_max_deg - f.geometry.el_min_deg, 25.0);
  EXPECT_EQ(preset("hdl64").intensity_max, 1.0);  // KITTI reflectance
  EXPECT_EQ(preset("wads").intensity_max, 255.0);
}

// ---------------------------------------------------------------- elevation tables from files

TEST(ElevationTable, ReadsAnyOrderWithCommentsSortedTopDown) {
  const std::string path = fixture("el.txt");
  std::ofstream(path) << "# beams\n-1.5\n\n 2.0  # top\n+0.25\r\n-10\n";
  auto t = read_elevation_table(path);
  ASSERT_TRUE(t.ok()) << t.error().message;
  EXPECT_EQ(*t, (std::vector<double>{2.0, 0.25, -1.5, -10.0}));
}

TEST(ElevationTable, ErrorsNameTheFileAndLine) {
  struct Case {
    const char* text;
    const char* message;
  };
  for (const Case& c : {Case{"1\n2\nabc\n", ":3: 'abc' is not a finite number"},
                        Case{"1\n2 3\n", ":2: expected one angle, got 2 values"},
                        Case{"1\n95\n", ":2: elevation 95 is outside [-90, 90] degrees"},
                        Case{"1\n# c\n-2\n1.0\n", ":4: elevation 1 repeats line 1"},
                        Case{"nan\n1\n", ":1: 'nan' is not a finite number"},
                        Case{"# nothing\n3\n", ": 1 elevations; a table needs at least 2"}}) {
    const std::string path = fixture("bad_el.txt");
    std::ofstream(path) << c.text;
    auto t = read_elevation_table(path);
    ASSERT_FALSE(t.ok()) << c.text;
    EXPECT_EQ(t.error().message, path + c.message);
  }
  auto missing = read_elevation_table(fixture("no_such_file.txt"));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, Errc::io);
}

TEST(ElevationTable, WadsPresetIsTheDatasetsTable) {
  LIDARQ_REQUIRE_DATA();
  auto file = read_elevation_table(test::data_path("wads_snow_sample/elevations_deg.txt"));
  ASSERT_TRUE(file.ok()) << file.error().message;
  EXPECT_EQ(preset("wads").geometry.row_elevation_deg, *file);
}

// ---------------------------------------------------------------- real frames

// KITTI's HDL-64E beams are not evenly spaced (1/3 degree above -8 degrees, 1/2 below), so 64
// uniform rows over -25..+3 (lidarq's default grid) give some rows two beams and leave others
// starved; the hdl64 table gives each beam its own row.
TEST(SensorsOnRealFrames, Hdl64TableAvoidsTheUniformBinningArtefactOnKitti) {
  LIDARQ_REQUIRE_DATA();
  const ImageGeometry uniform;  // 64 x 2048 over -25..+3
  const ImageGeometry table = preset("hdl64").geometry;
  ASSERT_EQ(uniform.rows, 64);
  ASSERT_EQ(table.cols, uniform.cols);
  for (int frame = 0; frame < 6; ++frame) {
    const std::string path = test::data_path("kitti_hdl64/00000" + std::to_string(frame) + ".bin");
    auto cloud = read_bin(path, BinFields::xyzi);
    ASSERT_TRUE(cloud.ok()) << cloud.error().message;
    ProjectionStats su, st;
    auto a = project(*cloud, uniform, &su);
    auto b = project(*cloud, table, &st);
    ASSERT_TRUE(a.ok() && b.ok());
    const auto fa = filled_per_row(*a), fb = filled_per_row(*b);
    const int a25 = starved_rows(fa, 0.25), b25 = starved_rows(fb, 0.25);
    const int a50 = starved_rows(fa, 0.5), b50 = starved_rows(fb, 0.5);
    const int a_empty = static_cast<int>(std::count(fa.begin(), fa.end(), 0));
    const int b_empty = static_cast<int>(std::count(fb.begin(), fb.end(), 0));
    SCOPED_TRACE(::testing::Message()
                 << path << ": uniform " << a_empty << " empty, " << a25 << " rows < 25% and " << a50
                 << " < 50% of the mean fill, " << su.pixels_filled << " pixels; hdl64 table "
                 << b_empty << " empty, " << b25 << " / " << b50 << ", " << st.pixels_filled
                 << " pixels");
    // Measured on frames 0-5: uniform has 2-3 rows under a quarter of the mean and 4-5 under
    // half; the table none under a quarter and at most one under half, and 6-7% more pixels
    // filled (fewer beams merged into one row).
    EXPECT_GE(a25, 2);
    EXPECT_GE(a50, 4);
    EXPECT_EQ(b_empty, 0);
    EXPECT_EQ(b25, 0);
    EXPECT_LE(b50, 1);
    EXPECT_GT(static_cast<double>(st.pixels_filled), 1.05 * static_cast<double>(su.pixels_filled));
    // The table's field of view keeps all but a few hundred stray near-range returns.
    EXPECT_LT(st.out_of_fov, cloud->size() / 200);
  }
}

TEST(SensorsOnRealFrames, EveryWadsPointLandsOnItsBeam) {
  LIDARQ_REQUIRE_DATA();
  auto cloud = read_bin(test::data_path("wads_snow_sample/sample.bin"), BinFields::xyzi);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  const ImageGeometry g = preset("wads").geometry;
  const auto& t = g.row_elevation_deg;
  std::vector<int> points_per_beam(t.size(), 0);
  double worst = 0;
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    const double el = elevation_deg(*cloud, i);
    std::size_t best = 0;
    for (std::size_t u = 1; u < t.size(); ++u)
      if (std::abs(t[u] - el) < std::abs(t[best] - el)) best = u;
    worst = std::max(worst, std::abs(t[best] - el));
    ++points_per_beam[best];
  }
  EXPECT_LT(worst, 0.001) << "a point is " << worst << " degrees from every beam";
  ProjectionStats s;
  auto image = project(*cloud, g, &s);
  ASSERT_TRUE(image.ok());
  EXPECT_EQ(s.out_of_fov, 0u);
  EXPECT_EQ(s.invalid, 0u);
  EXPECT_EQ(s.points_used, cloud->size());
  // Each row holds exactly its beam: row u's pixels hold points whose nearest beam is u.
  const auto filled = filled_per_row(*image);
  for (std::size_t u = 0; u < t.size(); ++u) {
    EXPECT_GT(filled[u], 0) << "row " << u;
    EXPECT_LE(filled[u], points_per_beam[u]) << "row " << u;
  }
  EXPECT_EQ(std::accumulate(points_per_beam.begin(), points_per_beam.end(), std::size_t{0}),
            cloud->size());
}

// ---------------------------------------------------------------- rows from rings

PointCloud ring_cloud() {
  // Three points at the same elevation (0) on rings 0, 2 and 3 of a 4-row image, one on a
  // ring past the table, and one without a valid range.
  PointCloud c;
  for (uint16_t ring : {0, 2, 3, 9}) {
    c.push_back(10.0f, 0.0f, 0.0f, static_cast<float>(ring));
    c.ring.push_back(ring);
  }
  c.push_back(0.0f, 0.0f, 0.0f, 1.0f);
  c.ring.push_back(1);
  return c;
}

ImageGeometry four_rows() {
  ImageGeometry g;
  g.rows = 4;
  g.cols = 8;
  g.el_max_deg = 2;
  g.el_min_deg = -2;
  return g;
}

TEST(RingProjection, RowsComeFromTheRingNotTheElevation) {
  ProjectionStats s;
  auto im = project(ring_cloud(), four_rows(), RingMapping::bottom_up(4), &s);
  ASSERT_TRUE(im.ok()) << im.error().message;
  EXPECT_EQ(s.points_in, 5u);
  EXPECT_EQ(s.points_used, 3u);
  EXPECT_EQ(s.invalid, 2u);  // ring 9 is past the table; the zero-range point
  EXPECT_EQ(s.out_of_fov, 0u);
  EXPECT_EQ(s.pixels_filled, 3u);
  // Azimuth 0 is the boundary between columns 3 and 4 of 8 over 360 degrees: column 4.
  EXPECT_FLOAT_EQ(im->range_at(3, 4), 10.0f);  // ring 0 -> row 3
  EXPECT_FLOAT_EQ(im->range_at(1, 4), 10.0f);  // ring 2 -> row 1
  EXPECT_FLOAT_EQ(im->range_at(0, 4), 10.0f);  // ring 3 -> row 0
  EXPECT_FLOAT_EQ(im->intensity_at(0, 4), 3.0f);
  EXPECT_FLOAT_EQ(im->range_at(2, 4), 0.0f);  // ring 1 had only the invalid point

  // By elevation, all three would share row 1 or 2 (elevation 0 is on their boundary).
  auto by_elevation = project(ring_cloud(), four_rows(), &s);
  ASSERT_TRUE(by_elevation.ok());
  EXPECT_EQ(s.pixels_filled, 1u);
}

TEST(RingProjection, ExcludedBeamsBadMappingsAndCloudsWithoutRings) {
  RingMapping m = RingMapping::top_down(4);
  m.ring_to_row[2] = -1;  // a beam the image leaves out
  ProjectionStats s;
  auto im = project(ring_cloud(), four_rows(), m, &s);
  ASSERT_TRUE(im.ok());
  EXPECT_EQ(s.out_of_fov, 1u);
  EXPECT_EQ(s.points_used, 2u);

  RingMapping bad{{0, 1, 4}};
  auto r = project(ring_cloud(), four_rows(), bad, &s);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "ring mapping sends ring 2 to row 4, outside the image's 4 rows");
  EXPECT_FALSE(project(ring_cloud(), four_rows(), RingMapping{}, &s).ok());

  PointCloud no_rings;
  no_rings.push_back(1, 0, 0, 0);
  auto nr = project(no_rings, four_rows(), RingMapping::top_down(4), &s);
  ASSERT_FALSE(nr.ok());
  EXPECT_EQ(nr.error().message,
            "rows from rings need a ring per point; the cloud has 0 rings for 1 points");
}

// RADIATE's HDL-32E: ring 0 is the lowest beam, so row = 31 - ring; away from the vehicle
// (where the beams' small offsets do not matter) the rows from rings are the rows from
// elevation.
TEST(SensorsOnRealFrames, RadiateRingsGiveTheHdl32Rows) {
  LIDARQ_REQUIRE_DATA();
  auto all = read_csv(test::data_path("radiate_fog_hdl32/velo_lidar/000018.csv"));
  ASSERT_TRUE(all.ok()) << all.error().message;
  ASSERT_TRUE(all->has_ring());
  PointCloud far;
  for (std::size_t i = 0; i < all->size(); ++i) {
    if (std::hypot(all->x[i], all->y[i]) < 5.0f) continue;
    far.push_back(all->x[i], all->y[i], all->z[i], all->intensity[i]);
    far.ring.push_back(all->ring[i]);
  }
  const SensorPreset p = preset("hdl32");
  EXPECT_EQ(p.rings.ring_to_row.front(), 31);
  EXPECT_EQ(p.rings.ring_to_row.back(), 0);
  ProjectionStats by_ring, by_el;
  auto a = project(far, p.geometry, p.rings, &by_ring);
  auto b = project(far, p.geometry, &by_el);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(by_ring.invalid + by_ring.out_of_fov, 0u);
  std::size_t same = 0, filled = 0;
  for (std::size_t k = 0; k < a->range.size(); ++k) {
    if (a->range[k] == 0 && b->range[k] == 0) continue;
    ++filled;
    same += a->range[k] == b->range[k];
  }
  ASSERT_GT(filled, 5000u);
  EXPECT_GT(static_cast<double>(same), 0.99 * static_cast<double>(filled))
      << same << " of " << filled << " pixels agree";
}

}  // namespace
}  // namespace lidarq
