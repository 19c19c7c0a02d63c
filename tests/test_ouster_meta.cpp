// Ouster metadata (src/io/ouster/ouster_meta.*) with numbers that are not integers of their
// field's range: a one-line error naming the field, never a cast out of range (a fuzz finding:
// columns_per_packet 6.7e101 was undefined behaviour in nlohmann's get<int>).

#include <gtest/gtest.h>

#include <string>

#include <nlohmann/json.hpp>

#include "io/ouster/ouster_meta.hpp"

namespace lidarq::ouster {
namespace {

using Json = nlohmann::json;

Json valid_meta() {
  return Json::parse(R"({
    "prod_sn": 122201000998,
    "initialization_id": 5431292,
    "beam_altitude_angles": [1.5, -1.5],
    "lidar_mode": "1024x10",
    "udp_port_lidar": 7502,
    "lidar_data_format": {
      "pixels_per_column": 2, "columns_per_frame": 1024, "columns_per_packet": 16,
      "pixel_shift_by_row": [0, 3], "column_window": [0, 1023],
      "udp_profile_lidar": "RNG19_RFL8_SIG16_NIR16"}})");
}

TEST(OusterMeta, TheValidOneParses) {
  auto m = parse_meta(valid_meta().dump());
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->beams, 2);
  EXPECT_EQ(m->cols, 1024);
  EXPECT_EQ(m->cols_per_packet, 16);
  EXPECT_EQ(m->port, 7502);
  EXPECT_EQ(m->serial, "122201000998");
}

TEST(OusterMeta, NumbersOutOfTheirFieldsRangeAreOneLineErrorsNamingTheField) {
  struct Bad {
    const char* key;  // in lidar_data_format, or at the top
    Json value;
  };
  const Bad cases[] = {
      {"columns_per_packet", 6.66667e101},   // the fuzz finding
      {"columns_per_packet", 16.5},
      {"columns_per_frame", Json(int64_t{1} << 40)},
      {"pixels_per_column", -1e300},
      {"pixels_per_column", -5},  // a second fuzz finding: the default shifts' length_error
      {"pixel_shift_by_row", Json::array({0, 1e20})},
      {"column_window", Json::array({0.5, 1023})},
      {"udp_port_lidar", Json(uint64_t{1} << 63)},
      {"prod_sn", -3},
      {"initialization_id", 1.5},
  };
  for (const Bad& b : cases) {
    Json meta = valid_meta();
    Json& where = meta.contains(b.key) ? meta : meta["lidar_data_format"];
    where[b.key] = b.value;
    if (std::string(b.key) == "pixels_per_column") where.erase("pixel_shift_by_row");
    auto m = parse_meta(meta.dump());
    ASSERT_FALSE(m) << b.key << " = " << b.value.dump();
    const std::string& e = m.error().message;
    EXPECT_NE(e.find(b.key), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
}

}  // namespace
}  // namespace lidarq::ouster
