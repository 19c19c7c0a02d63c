#pragma once
// ROS 1 bags, format 2.0 (http://wiki.ros.org/Bags/Format/2.0): chunks uncompressed, bz2 or
// lz4; connection and chunk-info records from the index at the end where the bag has one, a
// linear scan where it does not (a recording that was not closed).

#include <memory>
#include <string>

#include "io/ros/bag_source.hpp"

namespace lidarq::ros {

/// True when `head` starts with "#ROSBAG V2.0\n".
bool is_ros1_bag(std::string_view head);

/// Opens a ROS 1 bag; errors (no magic, an unreadable header) have no location.
Result<std::unique_ptr<MessageReader>> open_ros1_bag(const std::string& path);

}  // namespace lidarq::ros
