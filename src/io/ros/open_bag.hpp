#pragma once
// The ROS recordings' entry into open_frame_source.

#include <memory>
#include <optional>
#include <string>

#include "lidarq/frame_source.hpp"

namespace lidarq::ros {

/// A source for a ROS recording (.bag, .mcap, .db3, or a rosbag2 directory), picked by its
/// magic bytes; std::nullopt when `path` is not named as one. Errors name the file.
std::optional<Result<std::unique_ptr<FrameSource>>> open_bag_source(const std::string& path,
                                                                    const BagOptions& options);

}  // namespace lidarq::ros
