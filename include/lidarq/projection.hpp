#pragma once
// Point cloud -> range image: the first step of the metric.

#include <cstdint>

#include "lidarq/point_cloud.hpp"
#include "lidarq/range_image.hpp"

namespace lidarq {

/// What happened to the points of a frame during projection.
struct ProjectionStats {
  uint64_t points_in = 0;    // points in the cloud
  uint64_t points_used = 0;  // points inside the FOV with valid coordinates (before nearest-wins)
  uint64_t out_of_fov = 0;   // dropped: outside the field of view
  uint64_t invalid = 0;      // dropped: non-finite coordinates or range <= 0
  uint64_t pixels_filled = 0;  // pixels with a return after nearest-wins
};

/// Projects a cloud onto the geometry's grid (docs/METRIC.md, "Range image"): the nearest
/// point of each pixel wins and keeps its intensity. Fails only for an invalid geometry.
Result<RangeImage> project(const PointCloud& cloud, const ImageGeometry& geometry,
                           ProjectionStats* stats = nullptr);

}  // namespace lidarq
