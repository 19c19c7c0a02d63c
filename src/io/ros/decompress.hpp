#pragma once
// The chunk compressions of ROS 1 bags (bz2, lz4) and MCAP (zstd, lz4), through Debian's
// libbz2, liblz4 and libzstd, and the CRC-32 MCAP checks its chunks and summary with.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <memory>

#include "io/ros/byte_buffer.hpp"
#include "lidarq/result.hpp"

namespace lidarq::ros {

/// The largest chunk we decompress: far beyond any recorder's chunk size, small enough that a
/// corrupt size field cannot exhaust memory.
inline constexpr uint64_t kMaxChunkBytes = uint64_t{1} << 30;

/// Decompresses chunks one after another, reusing its output buffer and the libraries'
/// contexts (a zstd context is ~100 KiB to set up; a chunk is a few megabytes to clear).
class Decompressor {
 public:
  Decompressor();
  ~Decompressor();
  Decompressor(Decompressor&&) noexcept;
  Decompressor& operator=(Decompressor&&) noexcept;

  /// `in` decompressed (method "none", "bz2", "lz4" (LZ4 frame) or "zstd"; "" is "none"),
  /// which must come out exactly `size` bytes: `in` itself for "none", else this object's
  /// buffer, valid until the next call.
  Result<std::string_view> decompress(std::string_view method, std::string_view in, uint64_t size);

  /// The bytes its output buffer holds allocated.
  std::size_t capacity() const { return out_.capacity(); }

 private:
  struct Contexts;
  std::unique_ptr<Contexts> contexts_;
  ByteBuffer out_;
};

/// CRC-32 (ISO-HDLC, as zlib's crc32), continued from `crc`.
uint32_t crc32(std::string_view bytes, uint32_t crc = 0);

}  // namespace lidarq::ros
