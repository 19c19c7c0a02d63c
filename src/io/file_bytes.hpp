#pragma once
// Whole-file reads and writes shared by the readers: one read into one buffer, and errors that
// start with the path and say what the system said.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "io/pcd_layout.hpp"
#include "lidarq/io.hpp"
#include "lidarq/result.hpp"

namespace lidarq::io {

/// The whole file's bytes; "path: cannot open: No such file or directory", "path: cannot
/// read: Is a directory" and the like on failure (the path escaped by quote_bytes).
Result<std::string> read_file(const std::string& path);

/// Bytes read from files one after another into the same memory: it grows to the largest
/// file and is never zero-filled (every byte used is one read), so a stream of similar files
/// reads without touching the allocator or faulting in fresh pages.
class ByteBuffer {
 public:
  /// The bytes of the last read.
  std::string_view view() const { return {data_.get(), size_}; }

 private:
  friend Result<std::string_view> read_file_into(const std::string& path, ByteBuffer& buffer);
  void grow(std::size_t capacity, std::size_t keep);

  std::unique_ptr<char[]> data_;
  std::size_t size_ = 0, capacity_ = 0;
};

/// read_file into `buffer` (same messages): the file's bytes, valid until its next read.
Result<std::string_view> read_file_into(const std::string& path, ByteBuffer& buffer);

/// Whether `path` names something a reader can open, with read_file's messages when not: a
/// missing path or a directory is said to be one before a reader is picked by extension.
Status check_file_path(const std::string& path);

/// Writes `bytes` to `path`, replacing it.
Status write_file(const std::string& path, std::string_view bytes);

/// A ring value read as a number, checked to be a finite integer in [0, 65535]; on failure
/// the message says what is wrong with it (without a location: the caller adds one).
Result<uint16_t> ring_from_number(double value);

}  // namespace lidarq::io

namespace lidarq {
struct ReadBuffers::Impl {
  io::ByteBuffer bytes;
  io::PcdScratch pcd;
};
}  // namespace lidarq
