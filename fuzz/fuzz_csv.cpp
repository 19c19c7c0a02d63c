// read_csv on arbitrary bytes: separators, comments, numbers in any spelling.
#include "fuzz_support.hpp"
#include "lidarq/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto cloud = lidarq::read_csv(lidarq::fuzz::as_file(data, size));
  if (cloud) lidarq::fuzz::require_consistent(*cloud);
  else lidarq::fuzz::require_one_line(cloud.error().message);
  return 0;
}
