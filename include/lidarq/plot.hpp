#pragma once
// Pictures users would rather look at than read: line plots (score timelines, ROC curves,
// benchmark cost curves) as PNG or SVG, and RGB images as PNG. No plotting dependency: PNG
// through libpng, text from a small built-in bitmap font.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lidarq/result.hpp"

namespace lidarq::plot {

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
};

/// One curve (or scatter of markers) of a plot.
struct Series {
  std::string label;
  std::vector<double> x, y;
  Rgb color{31, 119, 180};
  bool markers = false;  // draw points instead of a line
};

/// A horizontal reference line, e.g. a detection threshold.
struct HLine {
  double y = 0;
  std::string label;
  Rgb color{214, 39, 40};
};

struct LinePlot {
  std::string title, x_label, y_label;
  std::vector<Series> series;
  std::vector<HLine> hlines;
  std::optional<double> x_min, x_max, y_min, y_max;  // unset: from the data
  bool log_x = false;
  bool log_y = false;
  int width = 1000;
  int height = 420;
};

/// Writes a line plot; the format follows the extension (.png or .svg).
Status write_plot(const std::string& path, const LinePlot& plot);

/// An 8-bit RGB raster, row-major, 3 bytes per pixel.
struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
  static Image filled(int width, int height, Rgb color);
  void set(int x, int y, Rgb c);
};

/// Draws text with the built-in bitmap font at (x, y) (top-left), `scale` pixels per font dot.
void draw_text(Image& image, int x, int y, const std::string& text, Rgb color, int scale = 1);

/// Writes an RGB image as PNG (libpng).
Status write_png(const std::string& path, const Image& image);

}  // namespace lidarq::plot
