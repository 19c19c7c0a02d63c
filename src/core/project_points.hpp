#pragma once
// The projection's definition, shared by both project() overloads and by the fast path's
// exact recomputation: they differ only in where a point's row comes from (its elevation, or
// its ring), so the per-point rule takes that as a function and the validity checks,
// nearest-wins rule and statistics stay in one place. Double precision, evaluated in source
// order: the files that instantiate it are compiled with -ffp-contract=off (src/CMakeLists.txt),
// so no fused multiply-add changes a range in its last bit.

#include <cmath>
#include <cstddef>
#include <cstdint>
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

/// Where one point goes: its pixel (row * cols + col) or kOutOfFov / kInvalid, and its range
/// as the image stores it.
struct PointPixel {
  int32_t code;
  float range;
};

/// The definition of where point i of the cloud lands; `row_of(i, el)` gives its row (el is
/// its elevation in degrees), kOutOfFov or kInvalid. `Cloud` is a PointCloud, or anything with
/// its size() and indexable x, y, z, intensity (point_rows.cpp reads NumPy rows in place).
template <class Cloud, class RowOf>
PointPixel exact_pixel(const Cloud& cloud, std::size_t i, const ImageGeometry& geometry,
                       RowOf& row_of) {
  const double x = cloud.x[i], y = cloud.y[i], z = cloud.z[i];
  const double r = std::sqrt(x * x + y * y + z * z);
  // The image stores float ranges; one outside the band of returns (docs/METRIC.md §1) would
  // count as no return in every backend anyway, so it is counted here as invalid.
  const float rf = static_cast<float>(r);
  if (!valid_range(rf)) return {kInvalid, rf};
  const double az = std::atan2(y, x) * kDeg;
  const double el = std::atan2(z, std::hypot(x, y)) * kDeg;
  const int u = row_of(i, el);
  if (u == kInvalid) return {kInvalid, rf};
  const int v = col_of_azimuth(az, geometry);
  if (u < 0 || v < 0) return {kOutOfFov, rf};
  return {static_cast<int32_t>(static_cast<int64_t>(u) * geometry.cols + v), rf};
}

/// Projects every point by the definition, one at a time: the reference the fast path
/// (core/fast_projection.hpp) is tested against. The geometry must be valid.
template <class Cloud, class RowOf>
RangeImage project_points(const Cloud& cloud, const ImageGeometry& geometry, RowOf row_of,
                          ProjectionStats* stats) {
  RangeImage image = RangeImage::empty(geometry);
  ProjectionStats s;
  s.points_in = cloud.size();
  const bool has_intensity = cloud.intensity.size() == cloud.size();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const PointPixel px = exact_pixel(cloud, i, geometry, row_of);
    if (px.code == kInvalid) {
      ++s.invalid;
      continue;
    }
    if (px.code == kOutOfFov) {
      ++s.out_of_fov;
      continue;
    }
    ++s.points_used;
    const auto p = static_cast<std::size_t>(px.code);
    if (image.range[p] == 0.0f || px.range < image.range[p]) {
      if (image.range[p] == 0.0f) ++s.pixels_filled;
      image.range[p] = px.range;
      image.intensity[p] = has_intensity ? cloud.intensity[i] : 0.0f;
    }
  }
  if (stats) *stats = s;
  return image;
}

/// Whether a projection can run: a valid geometry, and with `rings` a valid mapping and a ring
/// per point. The errors of project().
Status check_inputs(const PointCloud& cloud, const ImageGeometry& geometry,
                    const RingMapping* rings);

/// The reference projection (one thread, double precision, point by point), by elevation
/// rows or, with `rings`, by ring rows. Fails like project().
Result<RangeImage> project_reference(const PointCloud& cloud, const ImageGeometry& geometry,
                                     const RingMapping* rings, ProjectionStats* stats = nullptr);

/// project() of either kind: the fast path (lidarq/projector.hpp) on a projector shared by
/// the process.
Result<RangeImage> project_shared(const PointCloud& cloud, const ImageGeometry& geometry,
                                  const RingMapping* rings, ProjectionStats* stats);

}  // namespace lidarq::detail
