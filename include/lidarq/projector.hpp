#pragma once
// The projection for a stream of frames: multithreaded, vectorised, into an image it reuses.
// Every pixel is the one project() assigns by its double-precision definition (points within
// rounding distance of a pixel edge are recomputed by that definition), so it is project()
// without its cost: a steady stream of same-sized frames allocates nothing.

#include <cstdint>
#include <memory>
#include <span>

#include "lidarq/point_cloud.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/range_image.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

/// Where each point of a Projector's last frame landed, for work that needs the points' rows
/// and angles again (the input checks): valid until the Projector's next call.
struct PointLanding {
  /// Per point: its pixel, row * cols + col, or negative (not a valid return, or outside the
  /// field of view).
  std::span<const int32_t> code;
  /// Per point: the fast azimuth atan2(y, x) and elevation atan2(z, hypot(x, y)) in radians,
  /// within 1e-4 degrees of the exact ones (core/fast_projection.hpp's fast_angles).
  std::span<const float> azimuth_rad, elevation_rad;
  int cols = 0;
  /// The rows came from the cloud's rings, not from the elevations.
  bool rows_from_rings = false;
};

class Projector {
 public:
  /// `threads` workers in all, the calling thread included; 0 means one per core.
  explicit Projector(int threads = 0);
  ~Projector();
  Projector(const Projector&) = delete;
  Projector& operator=(const Projector&) = delete;

  /// Projects `cloud` into `out` (resized to the geometry, its old contents replaced), rows
  /// from elevation, or from rings when `rings` is given; fails like project(). One call at a
  /// time per Projector.
  Status project(const PointCloud& cloud, const ImageGeometry& geometry,
                 const RingMapping* rings, RangeImage& out, ProjectionStats* stats = nullptr);

  /// Points of the last call recomputed by the double-precision definition (they lay within
  /// the fast path's error of a pixel edge).
  uint64_t exact_points() const;

  /// Where the last call's points landed (empty before the first call).
  PointLanding last_landing() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lidarq
