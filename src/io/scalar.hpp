#pragma once
// The binary value types of PCD and PLY, read and written at any alignment in either byte
// order, so each reader walks its records with one loop whatever the field layout.

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace lidarq::io {

enum class Scalar : uint8_t { i8, u8, i16, u16, i32, u32, i64, u64, f32, f64 };

constexpr std::size_t size_of(Scalar t) {
  switch (t) {
    case Scalar::i8: case Scalar::u8: return 1;
    case Scalar::i16: case Scalar::u16: return 2;
    case Scalar::i32: case Scalar::u32: case Scalar::f32: return 4;
    case Scalar::i64: case Scalar::u64: case Scalar::f64: return 8;
  }
  return 0;
}

constexpr bool is_float(Scalar t) { return t == Scalar::f32 || t == Scalar::f64; }

namespace detail {
template <class T>
T load_raw(const char* p, bool swap) {
  static_assert(std::endian::native == std::endian::little, "assumes a little-endian host");
  using U = std::conditional_t<sizeof(T) == 1, uint8_t,
            std::conditional_t<sizeof(T) == 2, uint16_t,
            std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>>>;
  U u;
  std::memcpy(&u, p, sizeof u);
  if (swap) {
    if constexpr (sizeof(T) == 2) u = __builtin_bswap16(u);
    if constexpr (sizeof(T) == 4) u = __builtin_bswap32(u);
    if constexpr (sizeof(T) == 8) u = __builtin_bswap64(u);
  }
  return std::bit_cast<T>(u);
}
}  // namespace detail

/// The value of type `t` at p, byte-swapped first when `swap` (a big-endian file). 64-bit
/// integers beyond 2^53 round, which no coordinate, intensity or ring reaches.
inline double load_double(const char* p, Scalar t, bool swap) {
  using detail::load_raw;
  switch (t) {
    case Scalar::i8: return load_raw<int8_t>(p, swap);
    case Scalar::u8: return load_raw<uint8_t>(p, swap);
    case Scalar::i16: return load_raw<int16_t>(p, swap);
    case Scalar::u16: return load_raw<uint16_t>(p, swap);
    case Scalar::i32: return load_raw<int32_t>(p, swap);
    case Scalar::u32: return load_raw<uint32_t>(p, swap);
    case Scalar::i64: return static_cast<double>(load_raw<int64_t>(p, swap));
    case Scalar::u64: return static_cast<double>(load_raw<uint64_t>(p, swap));
    case Scalar::f32: return load_raw<float>(p, swap);
    case Scalar::f64: return load_raw<double>(p, swap);
  }
  return 0;
}

/// The value at p as a float; a float32 is copied bit for bit (NaN payloads included).
inline float load_float(const char* p, Scalar t, bool swap) {
  if (t == Scalar::f32) return detail::load_raw<float>(p, swap);
  return static_cast<float>(load_double(p, t, swap));
}

/// Appends `v`'s bytes to `out`, byte-swapped when `swap`.
template <class T, class Out>
void store(Out& out, T v, bool swap) {
  auto u = std::bit_cast<std::conditional_t<sizeof(T) == 2, uint16_t,
                         std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>>>(v);
  if (swap) {
    if constexpr (sizeof(T) == 2) u = __builtin_bswap16(u);
    if constexpr (sizeof(T) == 4) u = __builtin_bswap32(u);
    if constexpr (sizeof(T) == 8) u = __builtin_bswap64(u);
  }
  char b[sizeof u];
  std::memcpy(b, &u, sizeof u);
  out.append(b, sizeof u);
}

}  // namespace lidarq::io
