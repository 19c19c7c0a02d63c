#pragma once
// Point cloud -> range image: the first step of the metric.

#include <cstdint>
#include <vector>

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

/// Rows from the sensor's beam index instead of elevation: ring_to_row[ring] is the row of that
/// beam, or -1 for a beam the image leaves out. Rows then follow the scan exactly, whatever
/// the beam's calibration or the point's range does to its elevation.
struct RingMapping {
  std::vector<int> ring_to_row;

  /// row = rows - 1 - ring: Velodyne's convention (ring 0 is the lowest beam).
  static RingMapping bottom_up(int rows);
  /// row = ring: Ouster's and Hesai's convention (channel 0 is the highest beam).
  static RingMapping top_down(int rows);
};

/// Checks that every entry of a mapping is -1 or a row of the geometry.
Status validate(const RingMapping& mapping, const ImageGeometry& geometry);

/// Projects like the overload above, but a point's row comes from its `ring` through the
/// mapping; its elevation is not consulted (the column still comes from its azimuth). A ring
/// past the end of the table counts as invalid, a ring mapped to -1 as out_of_fov. Fails for an
/// invalid geometry or mapping, and for a cloud without a ring per point.
Result<RangeImage> project(const PointCloud& cloud, const ImageGeometry& geometry,
                           const RingMapping& rings, ProjectionStats* stats = nullptr);

}  // namespace lidarq
