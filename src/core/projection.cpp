#include "lidarq/projection.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <string>

#include "core/project_points.hpp"
#include "lidarq/projector.hpp"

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

namespace detail {

Status check_inputs(const PointCloud& cloud, const ImageGeometry& geometry,
                    const RingMapping* rings) {
  LIDARQ_TRY(validate(geometry));
  if (!rings) return {};
  LIDARQ_TRY(validate(*rings, geometry));
  if (cloud.ring.size() != cloud.size())
    return fail(Errc::invalid_argument,
                "rows from rings need a ring per point; the cloud has " +
                    std::to_string(cloud.ring.size()) + " rings for " +
                    std::to_string(cloud.size()) + " points");
  return {};
}

Result<RangeImage> project_reference(const PointCloud& cloud, const ImageGeometry& geometry,
                                     const RingMapping* rings, ProjectionStats* stats) {
  LIDARQ_TRY(check_inputs(cloud, geometry, rings));
  if (!rings)
    return project_points(
        cloud, geometry, [&](std::size_t, double el) { return row_of_elevation(el, geometry); },
        stats);
  const auto& table = rings->ring_to_row;
  return project_points(
      cloud, geometry,
      [&](std::size_t i, double) {
        const std::size_t ring = cloud.ring[i];
        if (ring >= table.size()) return kInvalid;
        return table[ring] < 0 ? kOutOfFov : table[ring];
      },
      stats);
}

// One-shot callers share one multithreaded projector; a caller that finds it busy (another
// thread projecting) projects on its own thread rather than wait.
Result<RangeImage> project_shared(const PointCloud& cloud, const ImageGeometry& geometry,
                                  const RingMapping* rings, ProjectionStats* stats) {
  static std::mutex mutex;
  static Projector shared;
  RangeImage image;
  std::unique_lock lock(mutex, std::try_to_lock);
  if (lock.owns_lock()) {
    LIDARQ_TRY(shared.project(cloud, geometry, rings, image, stats));
  } else {
    Projector own(1);
    LIDARQ_TRY(own.project(cloud, geometry, rings, image, stats));
  }
  return image;
}

}  // namespace detail

Result<RangeImage> project(const PointCloud& cloud, const ImageGeometry& geometry,
                           ProjectionStats* stats) {
  return detail::project_shared(cloud, geometry, nullptr, stats);
}

}  // namespace lidarq
