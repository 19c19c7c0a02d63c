#include "support/projection_points.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>

#include "support/test_env.hpp"

namespace lidarq::test {

namespace fs = std::filesystem;

std::vector<std::string> real_frames() {
  std::vector<std::string> out;
  for (const char* dir : {"kitti_hdl64", "kitti_fov_crop", "nuscenes_hdl32", "wads_snow_sample",
                          "radiate_fog_hdl32/velo_lidar"}) {
    const fs::path p = data_path(dir);
    if (!fs::is_directory(p)) continue;
    for (const auto& e : fs::directory_iterator(p)) {
      const std::string ext = e.path().extension().string();
      if (ext == ".bin" || ext == ".csv") out.push_back(e.path().string());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Points whose exact angle is a column or row edge (or a beam table's midpoint, or a field of
// view's edge), and their float neighbours on either side.
PointCloud points_on_edges(const ImageGeometry& g) {
  PointCloud c;
  const double rad = std::numbers::pi / 180.0;
  std::vector<double> az_edges, el_edges;
  for (int v = 0; v <= g.cols; ++v)
    az_edges.push_back(g.az_max_deg - v * (g.az_max_deg - g.az_min_deg) / g.cols);
  for (int u = 0; u <= g.rows; ++u)
    el_edges.push_back(g.el_max_deg - u * (g.el_max_deg - g.el_min_deg) / g.rows);
  const auto& t = g.row_elevation_deg;
  for (std::size_t u = 1; u < t.size(); ++u) el_edges.push_back((t[u - 1] + t[u]) / 2);
  for (double e : {g.el_max_deg, g.el_min_deg, 90.0, -90.0, 0.0}) el_edges.push_back(e);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> range(0.5, 80.0);
  auto add = [&](double az, double el) {
    const double r = range(rng);
    const float x = static_cast<float>(r * std::cos(el * rad) * std::cos(az * rad));
    const float y = static_cast<float>(r * std::cos(el * rad) * std::sin(az * rad));
    const float z = static_cast<float>(r * std::sin(el * rad));
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) {
        const float px = dx ? std::nextafter(x, dx * INFINITY) : x;
        const float py = dy ? std::nextafter(y, dy * INFINITY) : y;
        c.push_back(px, py, z, static_cast<float>(c.size()));
      }
  };
  std::uniform_real_distribution<double> any_az(-180.0, 180.0), any_el(-30.0, 20.0);
  for (double az : az_edges) add(az, any_el(rng));
  for (double el : el_edges)
    for (int k = 0; k < 8; ++k) add(any_az(rng), el);
  // And points swept across the margins the fast paths keep from an edge (1e-4 degrees for
  // the fast angles, about 5e-4 with float's roundings in the vector rules): from 1e-6 to
  // 1e-3 degrees on either side of every 8th column edge and every row edge.
  auto add_one = [&](double az, double el) {
    const double r = range(rng);
    c.push_back(static_cast<float>(r * std::cos(el * rad) * std::cos(az * rad)),
                static_cast<float>(r * std::cos(el * rad) * std::sin(az * rad)),
                static_cast<float>(r * std::sin(el * rad)), static_cast<float>(c.size()));
  };
  for (double off : {0.01, 0.03, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0})
    for (double sign : {-1.0, 1.0}) {
      const double d = sign * off * 1e-4;
      for (std::size_t v = 0; v < az_edges.size(); v += 8) add_one(az_edges[v] + d, any_el(rng));
      for (double el : el_edges) add_one(any_az(rng), el + d);
    }
  for (double az : {0.0, 90.0, -90.0, 180.0, -180.0, 45.0, -135.0}) add(az, 0.0);
  c.push_back(0.0f, 0.0f, 5.0f, 1.0f);    // on the z axis: no azimuth
  c.push_back(-0.0f, 0.0f, -5.0f, 1.0f);  // and with signed zeros
  c.push_back(-3.0f, -0.0f, 0.0f, 1.0f);  // azimuth -180 exactly
  c.push_back(-3.0f, 0.0f, 0.0f, 1.0f);   // azimuth +180 exactly
  return c;
}

}  // namespace lidarq::test
