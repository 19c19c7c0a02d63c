// ROR and DROR as frame scores: which points each filter would remove.

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>

#include <fmt/format.h>

#include "lidarq/baselines.hpp"
#include "sim/voxel_grid.hpp"

namespace lidarq {
namespace {

// Points with a non-finite coordinate are not indexed and count as removed: no filter keeps
// them.
std::vector<uint8_t> finite_points(const PointCloud& cloud) {
  std::vector<uint8_t> ok(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    ok[i] = std::isfinite(cloud.x[i]) && std::isfinite(cloud.y[i]) && std::isfinite(cloud.z[i]);
  return ok;
}

Status check_cloud(const PointCloud& cloud) {
  if (cloud.y.size() != cloud.size() || cloud.z.size() != cloud.size())
    return fail(Errc::invalid_argument, "point cloud arrays have different lengths");
  if (cloud.size() > UINT32_MAX)
    return fail(Errc::invalid_argument, "point cloud has more than 2^32 points");
  return {};
}

// Runs a radius filter whose radius may differ per point; `grid_for(radius)` gives the grid
// to search.
template <class RadiusOf, class GridFor>
OutlierResult run_filter(const PointCloud& cloud, const std::vector<uint8_t>& usable,
                         int min_neighbors, RadiusOf radius_of, GridFor grid_for) {
  OutlierResult out;
  out.removed.assign(cloud.size(), 0);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    bool remove = !usable[i];
    if (!remove && min_neighbors > 0) {
      const double radius = radius_of(i);
      remove = grid_for(radius).count_neighbors(i, radius, min_neighbors) < min_neighbors;
    }
    out.removed[i] = remove ? 1 : 0;
    out.removed_count += remove ? 1 : 0;
  }
  out.fraction = cloud.size() ? double(out.removed_count) / double(cloud.size()) : 0.0;
  return out;
}

}  // namespace

Result<OutlierResult> radius_outlier_removal(const PointCloud& cloud, const RorParams& params) {
  LIDARQ_TRY(check_cloud(cloud));
  if (!(params.radius_m > 0.0) || !std::isfinite(params.radius_m) || params.min_neighbors < 0)
    return fail(Errc::invalid_argument,
                fmt::format("ROR needs a positive radius and min_neighbors >= 0 (got {} m, {})",
                            params.radius_m, params.min_neighbors));
  const std::vector<uint8_t> usable = finite_points(cloud);
  const sim::VoxelGrid grid(cloud, usable, params.radius_m);
  return run_filter(
      cloud, usable, params.min_neighbors, [&](std::size_t) { return params.radius_m; },
      [&](double) -> const sim::VoxelGrid& { return grid; });
}

Result<OutlierResult> dynamic_radius_outlier_removal(const PointCloud& cloud,
                                                     const DrorParams& params) {
  LIDARQ_TRY(check_cloud(cloud));
  if (!(params.radius_min_m > 0.0) || !std::isfinite(params.radius_min_m) ||
      !(params.beta >= 0.0) || !std::isfinite(params.beta) ||
      !(params.angular_resolution_deg >= 0.0) || !std::isfinite(params.angular_resolution_deg) ||
      params.min_neighbors < 0)
    return fail(Errc::invalid_argument,
                "DROR needs radius_min > 0, beta >= 0, angular resolution >= 0, min_neighbors >= 0");
  const std::vector<uint8_t> usable = finite_points(cloud);
  const double alpha = params.angular_resolution_deg * std::numbers::pi / 180.0;
  auto radius_of = [&](std::size_t i) {
    const double r = std::sqrt(double(cloud.x[i]) * cloud.x[i] + double(cloud.y[i]) * cloud.y[i] +
                               double(cloud.z[i]) * cloud.z[i]);
    return std::max(params.radius_min_m, params.beta * r * alpha);
  };
  // Level l has voxels of radius_min * 2^l; a query uses the smallest voxel >= its radius, so
  // it visits 27 voxels. Levels are built when first needed; radii beyond the last level visit
  // more voxels there, which stays correct.
  constexpr int kLevels = 12;
  std::vector<std::unique_ptr<sim::VoxelGrid>> levels(kLevels);
  auto grid_for = [&](double radius) -> const sim::VoxelGrid& {
    int l = 0;
    while (l + 1 < kLevels && params.radius_min_m * std::ldexp(1.0, l) < radius) ++l;
    if (!levels[l])
      levels[l] = std::make_unique<sim::VoxelGrid>(cloud, usable,
                                                   params.radius_min_m * std::ldexp(1.0, l));
    return *levels[l];
  };
  return run_filter(cloud, usable, params.min_neighbors, radius_of, grid_for);
}

}  // namespace lidarq
