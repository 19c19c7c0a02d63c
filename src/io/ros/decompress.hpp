#pragma once
// The chunk compressions of ROS 1 bags (bz2, lz4) and MCAP (zstd, lz4), through Debian's
// libbz2, liblz4 and libzstd, and the CRC-32 MCAP checks its chunks and summary with.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "lidarq/result.hpp"

namespace lidarq::ros {

/// The largest chunk we decompress: far beyond any recorder's chunk size, small enough that a
/// corrupt size field cannot exhaust memory.
inline constexpr uint64_t kMaxChunkBytes = uint64_t{1} << 30;

/// Decompresses `in` (method "none", "bz2", "lz4" (LZ4 frame) or "zstd"; "" is "none") into
/// `out`, which must come out exactly `size` bytes. `out` is reused across chunks.
Status decompress(std::string_view method, std::string_view in, uint64_t size, std::string& out);

/// CRC-32 (ISO-HDLC, as zlib's crc32), continued from `crc`.
uint32_t crc32(std::string_view bytes, uint32_t crc = 0);

}  // namespace lidarq::ros
