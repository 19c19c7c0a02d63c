#include "lidarq/quote_bytes.hpp"

#include <cstdint>

namespace lidarq {

namespace {

// The length of the valid UTF-8 sequence at the start of `s` (0 if there is none) and its
// code point: no overlong forms, no surrogates, nothing beyond U+10FFFF (RFC 3629).
std::size_t utf8_sequence(std::string_view s, char32_t& cp) {
  const auto b0 = static_cast<unsigned char>(s[0]);
  std::size_t n = 0;
  char32_t min = 0;
  if (b0 < 0x80) {
    cp = b0;
    return 1;
  } else if ((b0 & 0xE0) == 0xC0) {
    n = 2, cp = b0 & 0x1F, min = 0x80;
  } else if ((b0 & 0xF0) == 0xE0) {
    n = 3, cp = b0 & 0x0F, min = 0x800;
  } else if ((b0 & 0xF8) == 0xF0) {
    n = 4, cp = b0 & 0x07, min = 0x10000;
  } else {
    return 0;
  }
  if (s.size() < n) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    const auto b = static_cast<unsigned char>(s[k]);
    if ((b & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (b & 0x3F);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

bool printable(char32_t cp) {
  return !(cp < 0x20 || (cp >= 0x7F && cp <= 0x9F) || cp == 0x2028 || cp == 0x2029);
}

}  // namespace

bool needs_quoting(std::string_view bytes) {
  while (!bytes.empty()) {
    char32_t cp = 0;
    const std::size_t n = utf8_sequence(bytes, cp);
    if (n == 0 || !printable(cp)) return true;
    bytes.remove_prefix(n);
  }
  return false;
}

std::string quote_bytes(std::string_view bytes, std::size_t max_bytes) {
  static constexpr char kHex[] = "0123456789abcdef";
  const bool cut = bytes.size() > max_bytes;
  if (cut) bytes = bytes.substr(0, max_bytes);
  std::string out;
  out.reserve(bytes.size() + 3);
  while (!bytes.empty()) {
    char32_t cp = 0;
    std::size_t n = utf8_sequence(bytes, cp);
    // A sequence split by the cut is shown escaped, like any other incomplete one.
    if (n > 0 && printable(cp)) {
      out.append(bytes.substr(0, n));
    } else {
      n = n > 0 ? n : 1;
      for (std::size_t k = 0; k < n; ++k) {
        const auto b = static_cast<unsigned char>(bytes[k]);
        out += "\\x";
        out += kHex[b >> 4];
        out += kHex[b & 0xF];
      }
    }
    bytes.remove_prefix(n);
  }
  if (cut) out += "...";
  return out;
}

}  // namespace lidarq
