// read_npy_range_image on arbitrary bytes: the NumPy header (magic, version, dict) and data.
#include "fuzz_support.hpp"
#include "lidarq/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto image = lidarq::read_npy_range_image(lidarq::fuzz::as_file(data, size), lidarq::ImageGeometry{});
  if (image) lidarq::fuzz::require_consistent(*image);
  else lidarq::fuzz::require_one_line(image.error().message);
  return 0;
}
