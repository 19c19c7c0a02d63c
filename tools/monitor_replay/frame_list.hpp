#pragma once
// The frames of a recorded drive and when each was taken: a directory of frame files plus,
// where the dataset has one, its timestamp file (RADIATE's velo_lidar.txt).

#include <string>
#include <vector>

#include "lidarq/result.hpp"

namespace lidarq::replay {

struct TimedFrame {
  std::string path;
  std::string name;   // the file name without extension, as reports print it
  double timestamp;   // seconds, the recording's clock
};

/// Lists DIR's frames in name order: files ending `ext` (".bin", ...), or when `ext` is empty
/// every .bin .csv .npy .pcd .ply (not .txt: datasets keep licences and tables in .txt files). RADIATE's layout (DIR/velo_lidar/ and DIR/velo_lidar.txt)
/// is recognised. Timestamps come from `timestamps` (empty: DIR/velo_lidar.txt when present);
/// without a timestamp file, frames are `1/rate_hz` apart. Fails naming the file and problem.
Result<std::vector<TimedFrame>> list_frames(const std::string& dir, const std::string& ext,
                                            const std::string& timestamps, double rate_hz);

}  // namespace lidarq::replay
