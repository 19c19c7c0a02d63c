// read_labels / attach_labels on arbitrary bytes, against clouds of several sizes: only a file
// of exactly one label per point may attach, and a refused one leaves the cloud as it was.
#include "fuzz_support.hpp"
#include "lidarq/labels.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = lidarq::fuzz::as_file(data, size);
  for (std::size_t points : {std::size_t{0}, size / 4, size / 4 + 1}) {
    lidarq::PointCloud cloud;
    for (std::size_t i = 0; i < points; ++i) cloud.push_back(1, 2, 3, 4);
    auto ok = lidarq::attach_labels(cloud, path);
    lidarq::fuzz::require_consistent(cloud);
    if (ok) {
      LIDARQ_FUZZ_REQUIRE(size % 4 == 0 && cloud.label.size() == points);
      for (uint32_t l : cloud.label) LIDARQ_FUZZ_REQUIRE(l <= 0xFFFFu);
    } else {
      LIDARQ_FUZZ_REQUIRE(cloud.label.empty());
      lidarq::fuzz::require_one_line(ok.error().message);
    }
  }
  return 0;
}
