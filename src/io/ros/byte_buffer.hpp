#pragma once
// Bytes a reader fills again and again (a chunk, a message): resized without being zeroed and
// kept at their largest size, so a steady read neither allocates nor clears memory that the
// next pread or decompression overwrites anyway (std::string::resize zero-fills what it adds).
// A buffer that must grow takes an eighth more than asked: chunks and messages of one stream
// differ by a few bytes (a cloud's point count, how well a chunk compresses), and each of them
// a little larger than the last must not allocate again.

#include <cstddef>
#include <memory>
#include <string_view>

namespace lidarq::ros {

class ByteBuffer {
 public:
  /// Makes the buffer n bytes long, its contents unspecified; returns where they are.
  char* resize(std::size_t n) {
    if (n > capacity_) {
      const std::size_t grown = n + n / 8;
      data_ = std::make_unique_for_overwrite<char[]>(grown);
      capacity_ = grown;
    }
    size_ = n;
    return data_.get();
  }
  std::size_t size() const { return size_; }
  /// The bytes it holds allocated (its largest size so far).
  std::size_t capacity() const { return capacity_; }
  std::string_view view() const { return {data_.get(), size_}; }
  operator std::string_view() const { return view(); }

 private:
  std::unique_ptr<char[]> data_;
  std::size_t size_ = 0, capacity_ = 0;
};

}  // namespace lidarq::ros
