#pragma once
// The Ouster sensor metadata JSON (what `ouster-cli` / the SDK save beside a capture): the
// packet profile, beam angles, columns and destaggering shifts needed to decode packets.

#include <cstdint>
#include <string>
#include <vector>

#include "lidarq/result.hpp"

namespace lidarq::ouster {

enum class Profile { legacy, rng19_rfl8_sig16_nir16, rng15_rfl8_nir8, rng19_rfl8_sig16_nir16_dual };
/// The profile's name as the metadata spells it.
const char* to_string(Profile p);

struct Meta {
  std::string prod_line;  // "OS-1-128"
  std::string serial;     // prod_sn
  uint64_t init_id = 0;   // initialization_id (0: not given)
  Profile profile = Profile::legacy;
  int beams = 0;          // pixels_per_column
  int cols = 0;           // columns_per_frame
  int frame_rate_hz = 0;  // the lidar_mode's rotations per second ("1024x10": 10; 0: not given)
  int cols_per_packet = 16;
  int window_start = 0;   // column_window
  int window_end = 0;
  int port = 7502;        // udp_port_lidar
  std::vector<double> altitude_deg;  // per beam
  std::vector<int> pixel_shift;      // per beam
  /// Bytes of one lidar packet under this profile.
  std::size_t packet_bytes() const;
  /// Bytes of one column (its header and pixels; LEGACY its status word too).
  std::size_t column_bytes() const;
  /// The columns a full frame has (the column window).
  int window_columns() const;
  /// Nanoseconds between two columns' timestamps at the lidar_mode's rate (0: rate unknown).
  double column_period_ns() const;
};

/// Parses the metadata (the flat layout of firmware 2.x and the nested one of SDK 0.10+).
/// Errors say which key is missing or wrong; the caller adds the file name.
Result<Meta> parse_meta(const std::string& json);

}  // namespace lidarq::ouster
