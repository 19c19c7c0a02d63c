#pragma once
// The frames every benchmark case scores: real KITTI and WADS clouds projected onto each
// sensor's image size, or synthetic frames of similar occupancy when the data is absent.

#include <string>
#include <vector>

#include "lidarq/range_image.hpp"

namespace lidarq::bench {

/// An image size the suite scores at.
struct Sensor {
  std::string name;
  int rows = 0;
  int cols = 0;
};
/// vlp16 16x1800, hdl32 32x2048, hdl64 64x2048, os128 128x1024 (the Ouster captures' size).
const std::vector<Sensor>& sensors();

/// A sensor's frames: `distinct` different ones, stored twice over in a row (plus `extra`
/// more) so that any `batch` consecutive frames from any start below `distinct` lie contiguous.
struct FramePool {
  std::vector<RangeImage> ring;
  int distinct = 0;
  std::string source;  // "kitti+wads" or "synthetic"
};

/// Loads and projects the frames for `sensor`, long enough for batches of `max_batch`.
FramePool load_frames(const Sensor& sensor, int max_batch);

}  // namespace lidarq::bench
