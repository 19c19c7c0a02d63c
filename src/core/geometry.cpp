#include "lidarq/geometry.hpp"

#include <cmath>
#include <string>

#include <fmt/format.h>

namespace lidarq {

bool ImageGeometry::full_circle() const {
  return std::abs((az_max_deg - az_min_deg) - 360.0) < 1e-9;
}

double ImageGeometry::row_angle(int u) const {
  if (!row_elevation_deg.empty()) return row_elevation_deg[static_cast<std::size_t>(u)];
  return el_max_deg - (u + 0.5) * delta_el();
}

Status validate(const ImageGeometry& g) {
  if (g.rows <= 0 || g.cols <= 0)
    return fail(Errc::invalid_argument, fmt::format("image size {}x{} is empty", g.rows, g.cols));
  // 2^26 pixels (8192 x 8192) is far beyond any sensor and keeps every buffer size in range.
  if (static_cast<int64_t>(g.rows) * g.cols > (int64_t{1} << 26))
    return fail(Errc::invalid_argument,
                fmt::format("image size {}x{} is larger than 2^26 pixels", g.rows, g.cols));
  if (!std::isfinite(g.el_max_deg) || !std::isfinite(g.el_min_deg) || g.el_max_deg <= g.el_min_deg)
    return fail(Errc::invalid_argument,
                fmt::format("empty elevation field of view: fov-up {} must be above fov-down {}",
                            g.el_max_deg, g.el_min_deg));
  if (g.el_max_deg > 90.0 || g.el_min_deg < -90.0)
    return fail(Errc::invalid_argument, "elevation field of view must lie within [-90, 90] degrees");
  if (!std::isfinite(g.az_max_deg) || !std::isfinite(g.az_min_deg) || g.az_max_deg <= g.az_min_deg)
    return fail(Errc::invalid_argument,
                fmt::format("empty azimuth field of view: az-max {} must be above az-min {}",
                            g.az_max_deg, g.az_min_deg));
  if (g.az_max_deg - g.az_min_deg > 360.0 + 1e-9 || g.az_min_deg < -360.0 || g.az_max_deg > 360.0)
    return fail(Errc::invalid_argument, "azimuth field of view must span at most 360 degrees");
  if (!g.row_elevation_deg.empty()) {
    if (static_cast<int>(g.row_elevation_deg.size()) != g.rows)
      return fail(Errc::invalid_argument,
                  fmt::format("elevation table has {} entries for {} rows",
                              g.row_elevation_deg.size(), g.rows));
    for (std::size_t u = 0; u < g.row_elevation_deg.size(); ++u) {
      if (!std::isfinite(g.row_elevation_deg[u]))
        return fail(Errc::invalid_argument, fmt::format("elevation table entry {} is not finite", u));
      // Two rows at one angle would make the inverse-square weight between them infinite.
      if (u > 0 && !(g.row_elevation_deg[u] < g.row_elevation_deg[u - 1]))
        return fail(Errc::invalid_argument,
                    fmt::format("elevation table must strictly decrease from row 0 (top): row {} "
                                "is {} after {}",
                                u, g.row_elevation_deg[u], g.row_elevation_deg[u - 1]));
    }
  }
  return {};
}

}  // namespace lidarq
