#pragma once
// sensor_msgs/PointCloud2, read from its ROS 1 serialization or its ROS 2 CDR one, and turned
// into a PointCloud by each field's datatype and offset.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "lidarq/point_cloud.hpp"
#include "lidarq/result.hpp"

namespace lidarq::ros {

/// The type names a PointCloud2 topic carries (ROS 1 and ROS 2 spellings).
bool is_pointcloud2_type(std::string_view type);

/// How a message's bytes are serialized.
enum class MessageEncoding { ros1, cdr };

/// One sensor_msgs/PointField.
struct PointField2 {
  std::string name;
  uint32_t offset = 0;
  uint8_t datatype = 0;  // 1..8: INT8 UINT8 INT16 UINT16 INT32 UINT32 FLOAT32 FLOAT64
  uint32_t count = 1;
};

/// A PointCloud2 message; `data` points into the message's bytes.
struct PointCloud2Msg {
  int64_t stamp_sec = 0;
  uint32_t stamp_nsec = 0;
  std::string frame_id;
  uint32_t height = 0;
  uint32_t width = 0;
  std::vector<PointField2> fields;
  bool is_bigendian = false;
  uint32_t point_step = 0;
  uint32_t row_step = 0;
  std::string_view data;
  bool is_dense = false;

  /// The header stamp in nanoseconds.
  int64_t stamp_ns() const { return stamp_sec * 1000000000LL + stamp_nsec; }
};

/// Parses a message's bytes. Errors say what is malformed, without a location.
Result<PointCloud2Msg> parse_pointcloud2(std::string_view bytes, MessageEncoding encoding);
/// parse_pointcloud2 into `msg`, every member set anew and its strings and field list reused,
/// so parsing message after message into one allocates nothing once they have grown. After an
/// error `msg` holds part of the message.
Status parse_pointcloud2_into(std::string_view bytes, MessageEncoding encoding,
                              PointCloud2Msg& msg);

/// The points of a message: x, y, z; intensity from the field named `intensity_field`
/// (--intensity-field: that exact name, of any datatype; an error listing the message's fields
/// when it has none of that name, or when it is x, y, z or the ring), or when that is empty
/// from `intensity`, `reflectivity` or `i` (first present wins; 0 without one, and
/// has_intensity_field false); ring from `ring`, `channel` or `laser_id`, else the row of an
/// organized cloud (height > 1). Checks the layout: data of at least row_step x height bytes,
/// every field inside point_step, known datatypes, x, y and z present.
Result<PointCloud> decode_pointcloud2(const PointCloud2Msg& msg,
                                      std::string_view intensity_field = {});
/// decode_pointcloud2 into `cloud`: every member set anew (ring and label emptied where the
/// message has none) and its arrays reused, so a stream decoded into one cloud allocates
/// nothing once they have grown (a named field included). After an error `cloud` holds part
/// of the points.
Status decode_pointcloud2_into(const PointCloud2Msg& msg, PointCloud& cloud,
                               std::string_view intensity_field = {});

}  // namespace lidarq::ros
