#pragma once
// Points held by someone else as rows of float32 fields (x y z intensity [ring]), such as a
// NumPy (N, 4) or (N, 5) array: projected where they lie, without a copy into a PointCloud.

#include <cstddef>

#include "lidarq/frame_setup.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

/// `count` points of `stride` floats each (>= 4: x, y, z, intensity; a 5th is the ring),
/// row-major from `data`. The memory stays the caller's and must outlive the call.
struct PointRows {
  const float* data = nullptr;
  std::size_t count = 0;
  std::size_t stride = 4;
  bool has_ring() const { return stride >= 5; }
};

/// frame_image for points in rows: the same projection, statistics and grid check as for a
/// PointCloud holding the same values (rows from the 5th field when the setup takes rows from
/// rings; each must then be a ring number as a .bin reader accepts it). Labels need files, so
/// a setup that attaches them is refused.
Result<SetupFrame> frame_image(const PointRows& points, const FrameSetup& setup);

}  // namespace lidarq
