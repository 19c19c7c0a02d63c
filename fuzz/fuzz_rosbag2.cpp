// rosbag2 SQLite databases (libsqlite3 on corrupt files; our queries and blobs), read as a FrameSource to the end.
#include "fuzz_bag_support.hpp"
#include "io/ros/rosbag2_sqlite.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = lidarq::fuzz::as_file(data, size);
  lidarq::fuzz::read_bag(lidarq::ros::open_rosbag2_sqlite(path), path);
  return 0;
}
