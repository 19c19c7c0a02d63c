// read_bin on arbitrary bytes, as both record layouts (4 and 5 float32 per point).
#include "fuzz_support.hpp"
#include "lidarq/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = lidarq::fuzz::as_file(data, size);
  for (auto fields : {lidarq::BinFields::xyzi, lidarq::BinFields::xyzir}) {
    auto cloud = lidarq::read_bin(path, fields);
    if (!cloud) {
      lidarq::fuzz::require_one_line(cloud.error().message);
      continue;
    }
    lidarq::fuzz::require_consistent(*cloud);
    const std::size_t record = fields == lidarq::BinFields::xyzi ? 16 : 20;
    LIDARQ_FUZZ_REQUIRE(cloud->size() * record == size);
    LIDARQ_FUZZ_REQUIRE(cloud->has_ring() == (fields == lidarq::BinFields::xyzir) || cloud->size() == 0);
  }
  return 0;
}
