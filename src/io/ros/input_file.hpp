#pragma once
// A file read by offset (pread), so the container readers hold only the record or chunk they
// are on, never the file: a 10 GB bag is read in the memory of its largest chunk.

#include <cstdint>
#include <string>

#include "io/ros/byte_buffer.hpp"
#include "lidarq/result.hpp"

namespace lidarq::ros {

/// The most read_at reads at once (a chunk, a message): 1 GiB.
inline constexpr uint64_t kMaxRead = uint64_t{1} << 30;

class InputFile {
 public:
  InputFile() = default;
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  InputFile(InputFile&& other) noexcept;
  InputFile& operator=(InputFile&& other) noexcept;
  ~InputFile();

  /// Opens `path` for reading; errors say what the system said.
  static Result<InputFile> open(const std::string& path);

  uint64_t size() const { return size_; }
  /// Reads exactly n bytes at `offset` into `out` (resized); an error past the end says
  /// "truncated" and where.
  Status read_at(uint64_t offset, uint64_t n, std::string& out) const;
  /// The same into a reused buffer (chunks, messages: nothing is zeroed first).
  Status read_at(uint64_t offset, uint64_t n, ByteBuffer& out) const;

 private:
  Status check(uint64_t offset, uint64_t n) const;
  Status read_into(uint64_t offset, uint64_t n, char* out) const;

  int fd_ = -1;
  uint64_t size_ = 0;
};

}  // namespace lidarq::ros
