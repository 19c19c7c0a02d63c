// read_ply on arbitrary bytes: ascii and both binary byte orders, any property types.
#include "fuzz_support.hpp"
#include "lidarq/ply.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto cloud = lidarq::read_ply(lidarq::fuzz::as_file(data, size));
  if (cloud) lidarq::fuzz::require_consistent(*cloud);
  else lidarq::fuzz::require_one_line(cloud.error().message);
  return 0;
}
