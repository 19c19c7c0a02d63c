#pragma once
// A bounds-checked reader of little- or big-endian values over bytes in memory: the records of
// ROS 1 bags, MCAP and CDR messages are walked with it, and a read past the end sets a sticky
// failure flag instead of touching memory beyond the buffer.

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>

namespace lidarq::ros {

class ByteCursor {
 public:
  explicit ByteCursor(std::string_view bytes, bool big_endian = false)
      : bytes_(bytes), big_(big_endian) {}

  bool ok() const { return ok_; }
  std::size_t pos() const { return pos_; }
  std::size_t left() const { return ok_ ? bytes_.size() - pos_ : 0; }
  void set_big_endian(bool big) { big_ = big; }

  uint8_t u8() { return load<uint8_t>(); }
  uint16_t u16() { return load<uint16_t>(); }
  uint32_t u32() { return load<uint32_t>(); }
  uint64_t u64() { return load<uint64_t>(); }
  int32_t i32() { return static_cast<int32_t>(load<uint32_t>()); }

  /// The next n bytes (empty and failed when fewer are left).
  std::string_view bytes(std::size_t n) {
    if (!ok_ || n > bytes_.size() - pos_) {
      ok_ = false;
      return {};
    }
    std::string_view out = bytes_.substr(pos_, n);
    pos_ += n;
    return out;
  }
  /// Whatever is left.
  std::string_view rest() { return bytes(left()); }
  void skip(std::size_t n) { (void)bytes(n); }
  /// Moves to the next multiple of n counted from `origin` (CDR aligns from after its
  /// encapsulation header).
  void align(std::size_t n, std::size_t origin) {
    if (!ok_ || pos_ < origin) return;
    const std::size_t rem = (pos_ - origin) % n;
    if (rem != 0) skip(n - rem);
  }

 private:
  template <class T>
  T load() {
    std::string_view b = bytes(sizeof(T));
    if (b.size() != sizeof(T)) return 0;
    T v;
    std::memcpy(&v, b.data(), sizeof v);
    if (big_) {
      if constexpr (sizeof(T) == 2) v = __builtin_bswap16(v);
      if constexpr (sizeof(T) == 4) v = __builtin_bswap32(v);
      if constexpr (sizeof(T) == 8) v = __builtin_bswap64(v);
    }
    return v;
  }

  std::string_view bytes_;
  std::size_t pos_ = 0;
  bool big_ = false;
  bool ok_ = true;
};

}  // namespace lidarq::ros
