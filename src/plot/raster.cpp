// Drawing on an Image: pixels, lines, rectangles and bitmap text. Everything clips to the
// image, so callers may draw partly outside it.

#include <algorithm>
#include <cstdlib>

#include "lidarq/plot.hpp"
#include "plot/font.hpp"

namespace lidarq::plot {

Image Image::filled(int width, int height, Rgb color) {
  Image im;
  im.width = std::max(0, width);
  im.height = std::max(0, height);
  im.rgb.resize(static_cast<std::size_t>(im.width) * im.height * 3);
  for (std::size_t i = 0; i < im.rgb.size(); i += 3) {
    im.rgb[i] = color.r;
    im.rgb[i + 1] = color.g;
    im.rgb[i + 2] = color.b;
  }
  return im;
}

void Image::set(int x, int y, Rgb c) {
  if (x < 0 || y < 0 || x >= width || y >= height) return;
  const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 3;
  rgb[i] = c.r;
  rgb[i + 1] = c.g;
  rgb[i + 2] = c.b;
}

Rgb Image::at(int x, int y) const {
  if (x < 0 || y < 0 || x >= width || y >= height) return {};
  const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 3;
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

int text_width(const std::string& text, int scale) {
  if (text.empty()) return 0;
  return (static_cast<int>(text.size()) * font::kAdvance - 1) * scale;
}

int text_height(int scale) { return font::kGlyphHeight * scale; }

namespace {

// Calls dot(column, row) for every set dot of the text, in font dots from the top-left.
template <class Dot>
void for_each_dot(const std::string& text, Dot dot) {
  for (std::size_t k = 0; k < text.size(); ++k) {
    const auto& g = font::glyph(text[k]);
    for (int c = 0; c < font::kGlyphWidth; ++c)
      for (int r = 0; r < font::kGlyphHeight; ++r)
        if (g[c] >> r & 1) dot(static_cast<int>(k) * font::kAdvance + c, r);
  }
}

}  // namespace

void draw_text(Image& image, int x, int y, const std::string& text, Rgb color, int scale) {
  for_each_dot(text, [&](int c, int r) { fill_rect(image, x + c * scale, y + r * scale, scale, scale, color); });
}

void draw_text_up(Image& image, int x, int y, const std::string& text, Rgb color, int scale) {
  // Rotated anticlockwise: the text's left edge ends at the bottom of the box.
  const int w = text_width(text, scale);
  for_each_dot(text, [&](int c, int r) {
    fill_rect(image, x + r * scale, y + w - (c + 1) * scale, scale, scale, color);
  });
}

void fill_rect(Image& image, int x, int y, int width, int height, Rgb color) {
  const int x0 = std::max(0, x), y0 = std::max(0, y);
  const int x1 = std::min(image.width, x + width), y1 = std::min(image.height, y + height);
  for (int yy = y0; yy < y1; ++yy)
    for (int xx = x0; xx < x1; ++xx) image.set(xx, yy, color);
}

void draw_rect(Image& image, int x, int y, int width, int height, Rgb color, int thickness) {
  const int t = std::min({thickness, (width + 1) / 2, (height + 1) / 2});
  if (t <= 0) return;
  fill_rect(image, x, y, width, t, color);
  fill_rect(image, x, y + height - t, width, t, color);
  fill_rect(image, x, y, t, height, color);
  fill_rect(image, x + width - t, y, t, height, color);
}

void draw_line(Image& image, int x0, int y0, int x1, int y1, Rgb color, int thickness) {
  // Bresenham with a square brush; a huge span (a point far off the plot) is walked only as
  // far as it could touch the image.
  const long long span = std::llabs(static_cast<long long>(x1) - x0) + std::llabs(static_cast<long long>(y1) - y0);
  if (span > 8LL * (image.width + image.height + 16)) {
    // Shorten by bisection toward a point inside; such lines come from clipped data only.
    const int mx = static_cast<int>((static_cast<long long>(x0) + x1) / 2);
    const int my = static_cast<int>((static_cast<long long>(y0) + y1) / 2);
    draw_line(image, x0, y0, mx, my, color, thickness);
    draw_line(image, mx, my, x1, y1, color, thickness);
    return;
  }
  const int half = (thickness - 1) / 2;
  const int dx = std::abs(x1 - x0), sx = x0 < x1 ? 1 : -1;
  const int dy = -std::abs(y1 - y0), sy = y0 < y1 ? 1 : -1;
  int err = dx + dy;
  for (;;) {
    if (thickness <= 1) image.set(x0, y0, color);
    else fill_rect(image, x0 - half, y0 - half, thickness, thickness, color);
    if (x0 == x1 && y0 == y1) break;
    const int e2 = 2 * err;
    if (e2 >= dy) { err += dy; x0 += sx; }
    if (e2 <= dx) { err += dx; y0 += sy; }
  }
}

}  // namespace lidarq::plot
