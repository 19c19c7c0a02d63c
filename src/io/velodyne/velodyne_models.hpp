#pragma once
// The Velodyne models lidarq decodes, from their manuals: laser elevations and azimuth offsets
// (in packet channel order), distance unit, firing timing, and the packet's product-ID byte.

#include <cstdint>
#include <span>
#include <string>

namespace lidarq::velodyne {

struct Model {
  const char* name;         // "HDL-32E", as records say it
  const char* sensor;       // as --sensor spells it: "hdl32", "vlp16", "vlp32c"
  uint8_t product_id;       // byte 1205 of a data packet
  int lasers;               // lasers per firing
  int firings_per_block;    // the VLP-16 fires its 16 lasers twice per 32-channel block
  double firing_us;         // one firing sequence, microseconds
  double distance_unit_m;   // a distance count, metres
  std::span<const double> elevation_deg;    // per laser, channel order
  /// Per laser, VeloView's rotCorrection: its returns lie at the block azimuth less it. Empty
  /// when all are 0.
  std::span<const double> azimuth_offset_deg;
};

/// Every model, HDL-32E first.
std::span<const Model> models();
/// The model of a product-ID byte; nullptr for one lidarq does not know.
const Model* model_by_product_id(uint8_t id);
/// The model --sensor names ("hdl32", "vlp16", "vlp32c"); nullptr otherwise.
const Model* model_by_sensor(const std::string& sensor);

// Data packet layout (all models but the HDL-64E, which has no product ID).
inline constexpr std::size_t kPacketBytes = 1206;
inline constexpr int kBlocks = 12;
inline constexpr std::size_t kBlockBytes = 100;
inline constexpr int kChannels = 32;
inline constexpr std::size_t kTimestampOffset = 1200;
inline constexpr std::size_t kReturnModeOffset = 1204;
inline constexpr std::size_t kProductIdOffset = 1205;
inline constexpr uint8_t kStrongest = 0x37;
inline constexpr uint8_t kLast = 0x38;
inline constexpr uint8_t kDual = 0x39;

}  // namespace lidarq::velodyne
