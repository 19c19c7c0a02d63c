// read_elevation_table on arbitrary bytes: a table read back is sorted strictly highest first,
// finite and inside [-90, 90], and valid as an image geometry's per-row angles.
#include <cmath>

#include "fuzz_support.hpp"
#include "lidarq/sensors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto table = lidarq::read_elevation_table(lidarq::fuzz::as_file(data, size));
  if (!table) {
    lidarq::fuzz::require_one_line(table.error().message);
    return 0;
  }
  const auto& t = *table;
  LIDARQ_FUZZ_REQUIRE(t.size() >= 2);
  for (std::size_t k = 0; k < t.size(); ++k) {
    LIDARQ_FUZZ_REQUIRE(std::isfinite(t[k]) && t[k] >= -90 && t[k] <= 90);
    if (k > 0) LIDARQ_FUZZ_REQUIRE(t[k] < t[k - 1]);
  }
  return 0;
}
