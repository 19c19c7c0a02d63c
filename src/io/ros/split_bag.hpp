#pragma once
// A rosbag2 recording split into several storage files (metadata.yaml's relative_file_paths:
// .db3 or .mcap files, as `ros2 bag record --max-bag-size` leaves them), read in order as one
// recording: its topics summed over the files, its messages one stream.

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "io/ros/bag_source.hpp"

namespace lidarq::ros {

/// One MessageReader over `files` (path, its reader), in the order given. Errors of a file's
/// messages name that file.
std::unique_ptr<MessageReader> split_bag_reader(
    std::vector<std::pair<std::string, std::unique_ptr<MessageReader>>> files);

}  // namespace lidarq::ros
