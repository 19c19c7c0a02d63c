// sensor_msgs/PointCloud2 on arbitrary bytes: the first byte picks the serialization (even: ROS
// 1, odd: CDR), the rest is the message; parsed, then decoded by its fields, and again with
// its last field named as the intensity.
#include "fuzz_support.hpp"
#include "io/ros/pointcloud2.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  using lidarq::ros::MessageEncoding;
  const auto encoding = data[0] % 2 ? MessageEncoding::cdr : MessageEncoding::ros1;
  const std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  auto msg = lidarq::ros::parse_pointcloud2(bytes, encoding);
  if (!msg) {
    lidarq::fuzz::require_one_line(msg.error().message);
    return 0;
  }
  LIDARQ_FUZZ_REQUIRE(msg->data.size() <= bytes.size());
  auto cloud = lidarq::ros::decode_pointcloud2(*msg);
  if (cloud) {
    lidarq::fuzz::require_consistent(*cloud);
    LIDARQ_FUZZ_REQUIRE(cloud->size() == uint64_t{msg->width} * msg->height);
  } else {
    lidarq::fuzz::require_one_line(cloud.error().message);
  }
  // --intensity-field naming the last field (of any datatype, a coordinate or the ring too).
  // A field may have an empty name, and an empty name is no name: the default fields then.
  if (!msg->fields.empty()) {
    const std::string& last = msg->fields.back().name;
    auto named = lidarq::ros::decode_pointcloud2(*msg, last);
    if (named) {
      lidarq::fuzz::require_consistent(*named);
      LIDARQ_FUZZ_REQUIRE(named->has_intensity_field || last.empty());
    } else {
      lidarq::fuzz::require_one_line(named.error().message);
    }
  }
  return 0;
}
