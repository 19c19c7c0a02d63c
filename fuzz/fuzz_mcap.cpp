// MCAP: records, chunks (zstd/lz4/none, CRCs), summary and footer, with and without a summary, read as a FrameSource to the end.
#include "fuzz_bag_support.hpp"
#include "io/ros/mcap.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = lidarq::fuzz::as_file(data, size);
  lidarq::fuzz::read_bag(lidarq::ros::open_mcap(path), path);
  return 0;
}
