#pragma once
// MCAP files (https://mcap.dev/spec), as ROS 2 writes them: schema encoding ros2msg, message
// encoding cdr (ros1 messages are read too). Chunks uncompressed, zstd or lz4, their CRCs
// checked; the summary section (statistics, chunk indexes) is used where the file has one and
// its CRC holds, else the data section is scanned.

#include <memory>
#include <string>
#include <string_view>

#include "io/ros/bag_source.hpp"

namespace lidarq::ros {

/// The 8 bytes every MCAP file starts and ends with.
inline constexpr std::string_view kMcapMagic{"\x89MCAP0\r\n", 8};

/// Opens an MCAP file; errors have no location.
Result<std::unique_ptr<MessageReader>> open_mcap(const std::string& path);

}  // namespace lidarq::ros
