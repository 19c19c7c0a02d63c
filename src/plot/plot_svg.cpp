// A line plot as SVG text, laid out exactly like the PNG (same margins, ticks and positions);
// text in a 10 px monospace font, whose 6 px advance matches the bitmap font's.

#include <fmt/format.h>

#include <cmath>
#include <string>

#include "lidarq/plot.hpp"
#include "plot/axes.hpp"

namespace lidarq::plot {

namespace {

std::string hex(Rgb c) { return fmt::format("#{:02x}{:02x}{:02x}", c.r, c.g, c.b); }

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default:
        // Control characters are not allowed in XML 1.0.
        if (static_cast<unsigned char>(c) >= 0x20 || c == '\t') out += c;
    }
  }
  return out;
}

void text(std::string& out, double x, double y, const std::string& s, const char* anchor,
          int size = 10, const std::string& color = "#1e1e1e", const std::string& extra = "") {
  out += fmt::format(R"(<text x="{:.1f}" y="{:.1f}" font-size="{}" text-anchor="{}" fill="{}"{}>{}</text>)",
                     x, y, size, anchor, color, extra, escape(s));
  out += '\n';
}

}  // namespace

std::string render_svg(const LinePlot& plot) {
  const detail::Layout l = detail::make_layout(plot);
  std::string o;
  o += fmt::format(R"(<svg xmlns="http://www.w3.org/2000/svg" width="{0}" height="{1}" viewBox="0 0 {0} {1}" font-family="monospace">)",
                   l.width, l.height);
  o += '\n';
  o += fmt::format(R"(<rect width="{}" height="{}" fill="#ffffff"/>)", l.width, l.height) + "\n";
  o += fmt::format(R"(<defs><clipPath id="plot-area"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath></defs>)",
                   l.left, l.top, l.right - l.left, l.bottom - l.top) + "\n";
  for (std::size_t i = 0; i < l.y.ticks.size(); ++i) {
    const double y = l.to_pixel(l.x.lo, l.y.ticks[i]).y;
    o += fmt::format(R"(<line x1="{}" y1="{:.1f}" x2="{}" y2="{:.1f}" stroke="#e4e4e4"/>)", l.left, y, l.right, y) + "\n";
    o += fmt::format(R"(<line x1="{}" y1="{:.1f}" x2="{}" y2="{:.1f}" stroke="#000000"/>)", l.left - 5, y, l.left, y) + "\n";
    text(o, l.left - 8, y + 3.5, l.y.labels[i], "end");
  }
  for (std::size_t i = 0; i < l.x.ticks.size(); ++i) {
    const double x = l.to_pixel(l.x.ticks[i], l.y.lo).x;
    o += fmt::format(R"(<line x1="{:.1f}" y1="{}" x2="{:.1f}" y2="{}" stroke="#e4e4e4"/>)", x, l.top, x, l.bottom) + "\n";
    o += fmt::format(R"(<line x1="{:.1f}" y1="{}" x2="{:.1f}" y2="{}" stroke="#000000"/>)", x, l.bottom, x, l.bottom + 5) + "\n";
    text(o, x, l.bottom + 15, l.x.labels[i], "middle");
  }
  o += fmt::format(R"(<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#000000"/>)",
                   l.left, l.top, l.right - l.left, l.bottom - l.top) + "\n";
  if (!plot.title.empty()) text(o, l.width / 2.0, 12 + 14, plot.title, "middle", 20);
  const int th = text_height(l.tick_scale);
  if (!plot.x_label.empty())
    text(o, (l.left + l.right) / 2.0, l.bottom + 8 + th + 10 + 7, plot.x_label, "middle");
  if (!plot.y_label.empty()) {
    const double cx = 10 + 5, cy = (l.top + l.bottom) / 2.0;
    text(o, cx, cy, plot.y_label, "middle", 10, "#1e1e1e",
         fmt::format(R"svg( transform="rotate(-90 {:.1f} {:.1f})")svg", cx, cy));
  }
  for (const auto& h : plot.hlines) {
    const double y = detail::hline_pixel(h, l);
    if (std::isnan(y)) continue;
    o += fmt::format(R"(<line class="hline" x1="{}" y1="{:.1f}" x2="{}" y2="{:.1f}" stroke="{}" stroke-dasharray="6 4"/>)",
                     l.left, y, l.right, y, hex(h.color)) + "\n";
    if (!h.label.empty()) text(o, l.left + 6, y - 4, h.label, "start", 10, hex(h.color));
  }
  for (const auto& s : plot.series) {
    const auto lines = detail::polylines(s, l);
    if (s.markers || lines.empty()) {
      for (const auto& p : detail::marker_points(s, l))
        o += fmt::format(R"(<rect class="marker" x="{:.1f}" y="{:.1f}" width="5" height="5" fill="{}"/>)",
                         p.x - 2.5, p.y - 2.5, hex(s.color)) + "\n";
      continue;
    }
    for (const auto& line : lines) {
      o += fmt::format(R"svg(<polyline class="series" data-label="{}" fill="none" stroke="{}" stroke-width="2" clip-path="url(#plot-area)" points=")svg",
                       escape(s.label), hex(s.color));
      for (const auto& p : line) o += fmt::format("{:.2f},{:.2f} ", p.x, p.y);
      o += "\"/>\n";
    }
  }
  const auto entries = detail::legend_entries(plot);
  if (!entries.empty()) {
    int widest = 0;
    for (const auto* s : entries) widest = std::max(widest, text_width(s->label, l.tick_scale));
    const int row = th + 6, w = widest + 40, h = static_cast<int>(entries.size()) * row + 8;
    const int x = l.right - w - 8, y = l.top + 8;
    o += fmt::format(R"(<g class="legend"><rect x="{}" y="{}" width="{}" height="{}" fill="#ffffff" stroke="#a0a0a0"/>)",
                     x, y, w, h) + "\n";
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const int cy = y + 4 + static_cast<int>(i) * row + row / 2 - 2;
      o += fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-width="2"/>)", x + 6, cy,
                       x + 26, cy, hex(entries[i]->color)) + "\n";
      text(o, x + 32, cy + 3.5, entries[i]->label, "start");
    }
    o += "</g>\n";
  }
  o += "</svg>\n";
  return o;
}

}  // namespace lidarq::plot
