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
  /// The colour at (x, y); black outside the image.
  Rgb at(int x, int y) const;
};

/// Draws text with the built-in bitmap font at (x, y) (top-left), `scale` pixels per font dot.
void draw_text(Image& image, int x, int y, const std::string& text, Rgb color, int scale = 1);

/// Writes an RGB image as PNG (libpng).
Status write_png(const std::string& path, const Image& image);

// ---- Added for the tools that compose their own pictures (lidarq render) and for tests. ----

/// Width and height in pixels of `text` drawn by draw_text at `scale`.
int text_width(const std::string& text, int scale = 1);
int text_height(int scale = 1);

/// Draws text rotated a quarter turn anticlockwise (reading bottom to top), its bounding box's
/// top-left at (x, y): for y-axis labels.
void draw_text_up(Image& image, int x, int y, const std::string& text, Rgb color, int scale = 1);

/// A straight line from (x0, y0) to (x1, y1), `thickness` pixels wide; clipped to the image.
void draw_line(Image& image, int x0, int y0, int x1, int y1, Rgb color, int thickness = 1);

/// A filled rectangle, and a rectangle's outline `thickness` pixels wide inside its bounds.
void fill_rect(Image& image, int x, int y, int width, int height, Rgb color);
void draw_rect(Image& image, int x, int y, int width, int height, Rgb color, int thickness = 1);

/// Perceptual colour maps: viridis (no red in it, so red marks stay visible) and turbo.
enum class Colormap { viridis, turbo };
/// The colour of `t` in [0, 1] (clamped; NaN gives the map's low end).
Rgb colormap(Colormap map, double t);

/// Reads an 8-bit RGB or RGBA PNG (alpha dropped), e.g. to check what write_png wrote.
Result<Image> read_png(const std::string& path);

/// The line plot as a raster (what write_plot writes as .png) and as SVG text.
Image render_plot(const LinePlot& plot);
std::string render_svg(const LinePlot& plot);

}  // namespace lidarq::plot
