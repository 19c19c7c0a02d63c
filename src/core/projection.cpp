#include "lidarq/projection.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace lidarq {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

// The row of elevation `el` (degrees), or -1 when it is outside the field of view. Both edges
// belong to the field of view; el == el_min lands in the last row rather than row M.
int row_of(double el, const ImageGeometry& g) {
  if (el > g.el_max_deg || el < g.el_min_deg) return -1;
  if (!g.row_elevation_deg.empty()) {
    // Nearest beam in a strictly decreasing table.
    const auto& t = g.row_elevation_deg;
    auto it = std::lower_bound(t.begin(), t.end(), el, [](double a, double b) { return a > b; });
    if (it == t.end()) return g.rows - 1;
    int u = static_cast<int>(it - t.begin());
    if (u > 0 && std::abs(t[u - 1] - el) <= std::abs(*it - el)) --u;
    return u;
  }
  const int row = static_cast<int>(std::floor((g.el_max_deg - el) / (g.el_max_deg - g.el_min_deg) * g.rows));
  return std::min(row, g.rows - 1);
}

// The column of azimuth `az` (degrees), or -1 when outside. A 360-degree field of view wraps
// column N to 0; a narrower one keeps both edges, az == az_min landing in the last column.
int col_of(double az, const ImageGeometry& g) {
  const double span = g.az_max_deg - g.az_min_deg;
  if (g.full_circle()) {
    while (az < g.az_min_deg) az += 360.0;
    while (az > g.az_max_deg) az -= 360.0;
  } else if (az > g.az_max_deg || az < g.az_min_deg) {
    return -1;
  }
  const int col = static_cast<int>(std::floor((g.az_max_deg - az) / span * g.cols));
  if (col >= g.cols) return g.full_circle() ? 0 : g.cols - 1;
  return std::max(col, 0);
}

}  // namespace

Result<RangeImage> project(const PointCloud& cloud, const ImageGeometry& geometry,
                           ProjectionStats* stats) {
  LIDARQ_TRY(validate(geometry));
  RangeImage image = RangeImage::empty(geometry);
  ProjectionStats s;
  s.points_in = cloud.size();
  const bool has_intensity = cloud.intensity.size() == cloud.size();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double x = cloud.x[i], y = cloud.y[i], z = cloud.z[i];
    const double r = std::sqrt(x * x + y * y + z * z);
    // The image stores float ranges, so a range must also be a positive finite float.
    const float rf = static_cast<float>(r);
    if (!std::isfinite(rf) || !(rf > 0.0f)) {
      ++s.invalid;
      continue;
    }
    const double az = std::atan2(y, x) * kDeg;
    const double el = std::atan2(z, std::hypot(x, y)) * kDeg;
    const int u = row_of(el, geometry);
    const int v = col_of(az, geometry);
    if (u < 0 || v < 0) {
      ++s.out_of_fov;
      continue;
    }
    ++s.points_used;
    const std::size_t p = static_cast<std::size_t>(u) * geometry.cols + v;
    if (image.range[p] == 0.0f || rf < image.range[p]) {
      if (image.range[p] == 0.0f) ++s.pixels_filled;
      image.range[p] = rf;
      image.intensity[p] = has_intensity ? cloud.intensity[i] : 0.0f;
    }
  }
  if (stats) *stats = s;
  return image;
}

}  // namespace lidarq
