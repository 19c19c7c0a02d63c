#pragma once
// The projection loop shared by both project() overloads: they differ only in where a point's
// row comes from (its elevation, or its ring), so the loop takes that as a function and the
// validity checks, nearest-wins rule and statistics stay in one place.

#include <cmath>
#include <cstddef>
#include <numbers>

#include "lidarq/projection.hpp"

namespace lidarq::detail {

inline constexpr double kDeg = 180.0 / std::numbers::pi;

/// What a row function returns for a point it has no row for.
inline constexpr int kOutOfFov = -1;
inline constexpr int kInvalid = -2;

/// The row of elevation `el` (degrees), or kOutOfFov.
int row_of_elevation(double el, const ImageGeometry& g);
/// The column of azimuth `az` (degrees), or kOutOfFov.
int col_of_azimuth(double az, const ImageGeometry& g);

/// Projects every point; `row_of(i, el)` gives point i's row (el is its elevation in degrees),
/// kOutOfFov or kInvalid. The geometry must be valid. `Cloud` is a PointCloud, or anything with
/// its size() and indexable x, y, z, intensity (point_rows.cpp reads NumPy rows in place).
template <class Cloud, class RowOf>
RangeImage project_points(const Cloud& cloud, const ImageGeometry& geometry, RowOf row_of,
                          ProjectionStats* stats) {
  RangeImage image = RangeImage::empty(geometry);
  ProjectionStats s;
  s.points_in = cloud.size();
  const bool has_intensity = cloud.intensity.size() == cloud.size();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double x = cloud.x[i], y = cloud.y[i], z = cloud.z[i];
    const double r = std::sqrt(x * x + y * y + z * z);
    // The image stores float ranges; one outside the band of returns (docs/METRIC.md §1) would
    // count as no return in every backend anyway, so it is counted here as invalid.
    const float rf = static_cast<float>(r);
    if (!valid_range(rf)) {
      ++s.invalid;
      continue;
    }
    const double az = std::atan2(y, x) * kDeg;
    const double el = std::atan2(z, std::hypot(x, y)) * kDeg;
    const int u = row_of(i, el);
    if (u == kInvalid) {
      ++s.invalid;
      continue;
    }
    const int v = col_of_azimuth(az, geometry);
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

}  // namespace lidarq::detail
