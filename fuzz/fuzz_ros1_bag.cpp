// ROS 1 bags: bag header, index or linear scan, none/bz2/lz4 chunks, connections, messages, read as a FrameSource to the end.
#include "fuzz_bag_support.hpp"
#include "io/ros/ros1_bag.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = lidarq::fuzz::as_file(data, size);
  lidarq::fuzz::read_bag(lidarq::ros::open_ros1_bag(path), path);
  return 0;
}
