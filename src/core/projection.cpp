#include "lidarq/projection.hpp"

#include <algorithm>
#include <cmath>

#include "core/project_points.hpp"

namespace lidarq {
namespace detail {

// Both edges belong to the field of view; el == el_min lands in the last row rather than row M.
int row_of_elevation(double el, const ImageGeometry& g) {
  if (el > g.el_max_deg || el < g.el_min_deg) return kOutOfFov;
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

// A 360-degree field of view wraps column N to 0; a narrower one keeps both edges, az == az_min
// landing in the last column.
int col_of_azimuth(double az, const ImageGeometry& g) {
  const double span = g.az_max_deg - g.az_min_deg;
  if (g.full_circle()) {
    while (az < g.az_min_deg) az += 360.0;
    while (az > g.az_max_deg) az -= 360.0;
  } else if (az > g.az_max_deg || az < g.az_min_deg) {
    return kOutOfFov;
  }
  const int col = static_cast<int>(std::floor((g.az_max_deg - az) / span * g.cols));
  if (col >= g.cols) return g.full_circle() ? 0 : g.cols - 1;
  return std::max(col, 0);
}

}  // namespace detail

Result<RangeImage> project(const PointCloud& cloud, const ImageGeometry& geometry,
                           ProjectionStats* stats) {
  LIDARQ_TRY(validate(geometry));
  return detail::project_points(
      cloud, geometry,
      [&](std::size_t, double el) { return detail::row_of_elevation(el, geometry); }, stats);
}

}  // namespace lidarq
