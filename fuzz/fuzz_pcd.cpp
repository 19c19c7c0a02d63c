// read_pcd on arbitrary bytes: ascii, binary and binary_compressed (LZF) headers and data.
#include "fuzz_support.hpp"
#include "lidarq/pcd.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto cloud = lidarq::read_pcd(lidarq::fuzz::as_file(data, size));
  if (cloud) lidarq::fuzz::require_consistent(*cloud);
  else lidarq::fuzz::require_one_line(cloud.error().message);
  return 0;
}
