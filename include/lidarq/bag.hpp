#pragma once
// ROS recordings (ROS 1 .bag, ROS 2 MCAP, rosbag2 SQLite) and the sensor_msgs/PointCloud2
// messages in them, read without a ROS installation.

#include <string>

namespace lidarq {

/// How ROS recordings are read (CLI: --topic, --intensity-field).
struct BagOptions {
  std::string topic;  // empty: the only PointCloud2 topic (several: an error listing them)
  /// The PointCloud2 field read as intensity, by its exact name; a message without it is an
  /// error naming the file, topic, message and the fields it has. Empty: the setup's
  /// intensity_field (open_frame_source), else `intensity`, `reflectivity` or `i`.
  std::string intensity_field;
  /// Opens a recording whose topic cannot be picked (none, or several PointCloud2 topics and
  /// no `topic`) as a source of no frames, for its summary_json (`lidarq info`).
  bool summary_only = false;
};

}  // namespace lidarq
