#pragma once
// The built-in 5x7 bitmap font the PNG pictures draw their text with.

#include <array>
#include <cstdint>

namespace lidarq::plot::font {

inline constexpr int kGlyphWidth = 5;   // dots
inline constexpr int kGlyphHeight = 7;  // dots
inline constexpr int kAdvance = 6;      // dots from one glyph to the next (1 dot gap)
inline constexpr int kLineHeight = 8;

/// The glyph of `c` as 5 columns, bit 0 the top dot; characters outside ASCII 32..126 draw '?'.
const std::array<uint8_t, 5>& glyph(char c);

}  // namespace lidarq::plot::font
