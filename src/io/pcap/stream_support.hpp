#pragma once
// What the Velodyne and Ouster streams share: the image geometry of a beam table, sensor time
// from a clock that counts past the hour, and the warnings a frame's completeness gives.

#include <cstdint>
#include <optional>
#include <string>
#include <span>
#include <vector>

#include "io/pcap/lidar_stream.hpp"

namespace lidarq::pcap {

/// Little-endian reads of packet fields (both vendors' packets are little-endian).
inline uint16_t le16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | p[1] << 8); }
inline uint32_t le32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
         static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24;
}

/// A full-circle geometry of `cols` columns whose rows are the beams sorted highest first;
/// `row_of_beam` (if given) gets each beam's row.
ImageGeometry geometry_from_elevations(std::span<const double> elevation_deg, int cols,
                                       std::vector<int>* row_of_beam);

/// Seconds since the epoch of a clock reading `past_hour` seconds past some hour, taking the
/// hour nearest to `near` (the arrival time).
double time_past_hour(double past_hour, double near);

/// Appends the warnings of `frame.completeness`: partial_rotation, missing_columns,
/// missing_packets, out_of_order_packets, duplicate_packets.
void add_completeness_warnings(CaptureFrame& frame);

/// The warning (kind "single_return") for a --return other than the default on a stream with
/// one return per pixel, whose `mode` ("strongest", "last", "LEGACY", ...) the message names:
/// there is nothing to choose, which the records should say rather than ignore the option.
/// nullopt for a dual stream or the default choice.
std::optional<FrameWarning> single_return_warning(ReturnChoice choice, bool dual,
                                                  const std::string& mode);

}  // namespace lidarq::pcap
