// A line plot as a raster: grid, frame, ticks and labels, the curves (2 px), markers,
// threshold lines with their labels, and a legend in the top-right corner.

#include <algorithm>
#include <cmath>

#include "lidarq/plot.hpp"
#include "plot/axes.hpp"

namespace lidarq::plot {

namespace {

constexpr Rgb kWhite{255, 255, 255}, kBlack{0, 0, 0}, kGrid{228, 228, 228}, kText{30, 30, 30};

int px(double v) { return static_cast<int>(std::lround(v)); }

void draw_markers(Image& im, const std::vector<detail::Point>& points, Rgb color) {
  for (const auto& p : points) fill_rect(im, px(p.x) - 2, px(p.y) - 2, 5, 5, color);
}

void draw_axes(Image& im, const detail::Layout& l, const LinePlot& plot) {
  const int ts = l.tick_scale, th = text_height(ts);
  for (std::size_t i = 0; i < l.y.ticks.size(); ++i) {
    const int y = px(l.to_pixel(l.x.lo, l.y.ticks[i]).y);
    draw_line(im, l.left, y, l.right, y, kGrid);
    draw_line(im, l.left - 5, y, l.left, y, kBlack);
    const std::string& s = l.y.labels[i];
    draw_text(im, l.left - 8 - text_width(s, ts), y - th / 2, s, kText, ts);
  }
  for (std::size_t i = 0; i < l.x.ticks.size(); ++i) {
    const int x = px(l.to_pixel(l.x.ticks[i], l.y.lo).x);
    draw_line(im, x, l.top, x, l.bottom, kGrid);
    draw_line(im, x, l.bottom, x, l.bottom + 5, kBlack);
    const std::string& s = l.x.labels[i];
    draw_text(im, x - text_width(s, ts) / 2, l.bottom + 8, s, kText, ts);
  }
  draw_rect(im, l.left, l.top, l.right - l.left + 1, l.bottom - l.top + 1, kBlack);
  if (!plot.title.empty())
    draw_text(im, (l.width - text_width(plot.title, l.title_scale)) / 2, 12, plot.title, kText,
              l.title_scale);
  if (!plot.x_label.empty())
    draw_text(im, (l.left + l.right - text_width(plot.x_label, ts)) / 2, l.bottom + 8 + th + 10,
              plot.x_label, kText, ts);
  if (!plot.y_label.empty())
    draw_text_up(im, 10, (l.top + l.bottom - text_width(plot.y_label, ts)) / 2, plot.y_label,
                 kText, ts);
}

void draw_legend(Image& im, const detail::Layout& l, const LinePlot& plot) {
  const auto entries = detail::legend_entries(plot);
  if (entries.empty()) return;
  const int ts = l.tick_scale, row = text_height(ts) + 6;
  int widest = 0;
  for (const auto* s : entries) widest = std::max(widest, text_width(s->label, ts));
  const int w = widest + 40, h = static_cast<int>(entries.size()) * row + 8;
  const int x = l.right - w - 8, y = l.top + 8;
  fill_rect(im, x, y, w, h, kWhite);
  draw_rect(im, x, y, w, h, Rgb{160, 160, 160});
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const int cy = y + 4 + static_cast<int>(i) * row + row / 2 - 2;
    if (entries[i]->markers) fill_rect(im, x + 13, cy - 2, 5, 5, entries[i]->color);
    else draw_line(im, x + 6, cy, x + 26, cy, entries[i]->color, 2);
    draw_text(im, x + 32, cy - text_height(ts) / 2, entries[i]->label, kText, ts);
  }
}

}  // namespace

Image render_plot(const LinePlot& plot) {
  const detail::Layout l = detail::make_layout(plot);
  Image im = Image::filled(l.width, l.height, kWhite);
  draw_axes(im, l, plot);
  for (const auto& h : plot.hlines) {
    const double y = detail::hline_pixel(h, l);
    if (std::isnan(y)) continue;
    // Dashed, so a curve lying on the threshold stays visible.
    for (int x = l.left + 1; x < l.right; x += 10) draw_line(im, x, px(y), std::min(x + 5, l.right - 1), px(y), h.color);
    if (!h.label.empty())
      draw_text(im, l.left + 6, px(y) - text_height(l.tick_scale) - 3, h.label, h.color, l.tick_scale);
  }
  for (const auto& s : plot.series) {
    const auto lines = detail::polylines(s, l);
    if (s.markers || lines.empty()) {  // a lone point still shows
      draw_markers(im, detail::marker_points(s, l), s.color);
      continue;
    }
    for (const auto& line : lines)
      for (std::size_t i = 1; i < line.size(); ++i)
        draw_line(im, px(line[i - 1].x), px(line[i - 1].y), px(line[i].x), px(line[i].y), s.color, 2);
  }
  draw_legend(im, l, plot);
  return im;
}

}  // namespace lidarq::plot
