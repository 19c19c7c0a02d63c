// Axis ranges and ticks ("nice numbers": steps of 1, 2 or 5 times a power of ten; decades on log
// axes), the plot's margins from the sizes of its texts, and the curves clipped to the plot area.

#include "plot/axes.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace lidarq::plot::detail {

namespace {

double nice_step(double raw) {
  const double e = std::floor(std::log10(raw));
  const double f = raw / std::pow(10.0, e);
  const double nf = f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10;
  return nf * std::pow(10.0, e);
}

std::string linear_label(double v, double step) {
  if (v == 0) return "0";
  const double mag = std::max(std::abs(v), step);
  if (mag >= 1e6 || step < 1e-4) return fmt::format("{:.3g}", v);
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  return fmt::format("{:.{}f}", v, decimals);
}

std::string log_label(double v) { return fmt::format("{:g}", v); }

void linear_ticks(Axis& a, bool loose, int target) {
  const double step = nice_step((a.hi - a.lo) / std::max(1, target - 1));
  if (loose) {
    a.lo = std::floor(a.lo / step + 1e-9) * step;
    a.hi = std::ceil(a.hi / step - 1e-9) * step;
  }
  for (double k = std::ceil(a.lo / step - 1e-9); k * step <= a.hi + step * 1e-9; ++k) {
    double v = k * step;
    if (std::abs(v) < step * 1e-9) v = 0;
    a.ticks.push_back(v);
    a.labels.push_back(linear_label(v, step));
  }
}

void log_ticks(Axis& a, bool loose) {
  double e0 = std::log10(a.lo), e1 = std::log10(a.hi);
  if (loose) {
    e0 = std::floor(e0 + 1e-9);
    e1 = std::ceil(e1 - 1e-9);
    a.lo = std::pow(10.0, e0);
    a.hi = std::pow(10.0, e1);
  }
  const double decades = e1 - e0;
  const int every = std::max(1, static_cast<int>(std::ceil(decades / 8)));
  // Within two decades the decade ticks alone are too few: add 2x and 5x.
  const std::vector<double> mantissas = decades <= 2 ? std::vector<double>{1, 2, 5} : std::vector<double>{1};
  for (int e = static_cast<int>(std::floor(e0)); e <= static_cast<int>(std::ceil(e1)); ++e) {
    if (e % every != 0) continue;
    for (double m : mantissas) {
      const double v = m * std::pow(10.0, e);
      if (v < a.lo * (1 - 1e-9) || v > a.hi * (1 + 1e-9)) continue;
      a.ticks.push_back(v);
      a.labels.push_back(log_label(v));
    }
  }
}

// Liang-Barsky: clips the segment to the rectangle; false when nothing of it is inside.
bool clip(Point& p0, Point& p1, double x0, double y0, double x1, double y1) {
  double t0 = 0, t1 = 1;
  const double dx = p1.x - p0.x, dy = p1.y - p0.y;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {p0.x - x0, x1 - p0.x, p0.y - y0, y1 - p0.y};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0) t0 = std::max(t0, t);
    else t1 = std::min(t1, t);
    if (t0 > t1) return false;
  }
  // Interpolate from the nearer end: from a point 1e300 away the far end's coordinates would
  // cancel to garbage. The clamp absorbs the last rounding.
  const Point a = p0, b = p1;
  auto at = [&](double t) {
    const Point p = t <= 0.5 ? Point{a.x + t * dx, a.y + t * dy}
                             : Point{b.x - (1 - t) * dx, b.y - (1 - t) * dy};
    return Point{std::clamp(p.x, x0, x1), std::clamp(p.y, y0, y1)};
  };
  p0 = at(t0);
  p1 = at(t1);
  return true;
}

bool inside(const Point& p, const Layout& l) {
  return p.x >= l.left - 1e-6 && p.x <= l.right + 1e-6 && p.y >= l.top - 1e-6 && p.y <= l.bottom + 1e-6;
}

}  // namespace

bool Axis::accepts(double v) const { return std::isfinite(v) && (!log || v > 0); }

double Axis::unit(double v) const {
  if (log) return (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
  return (v - lo) / (hi - lo);
}

Axis make_axis(const std::vector<double>& values, std::optional<double> min,
               std::optional<double> max, bool log, bool loose, int target_ticks) {
  Axis a;
  a.log = log;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (double v : values)
    if (a.accepts(v)) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  if (min && a.accepts(*min)) lo = *min;
  if (max && a.accepts(*max)) hi = *max;
  if (!(lo <= hi)) {  // no data at all (or only the other end given)
    if (lo == std::numeric_limits<double>::infinity() && hi == -lo) {
      lo = log ? 1 : 0;
      hi = log ? 10 : 1;
    } else {
      std::swap(lo, hi);
      if (!std::isfinite(lo)) lo = log ? hi / 10 : hi - 1;
      if (!std::isfinite(hi)) hi = log ? lo * 10 : lo + 1;
    }
  }
  if (lo == hi) {  // a constant: centre it
    if (log) {
      lo /= 2;
      hi *= 2;
    } else {
      const double d = lo == 0 ? 1 : std::abs(lo) * 0.1;
      lo -= d;
      hi += d;
    }
  }
  a.lo = lo;
  a.hi = hi;
  if (log) log_ticks(a, loose);
  else linear_ticks(a, loose, target_ticks);
  return a;
}

Point Layout::to_pixel(double xv, double yv) const {
  return {left + x.unit(xv) * (right - left), bottom - y.unit(yv) * (bottom - top)};
}

Layout make_layout(const LinePlot& plot) {
  Layout l;
  l.width = std::max(plot.width, 120);
  l.height = std::max(plot.height, 80);
  std::vector<double> xs, ys;
  for (const auto& s : plot.series) {
    const std::size_t n = std::min(s.x.size(), s.y.size());
    for (std::size_t i = 0; i < n; ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
        xs.push_back(s.x[i]);
        ys.push_back(s.y[i]);
      }
  }
  for (const auto& h : plot.hlines) ys.push_back(h.y);
  l.x = make_axis(xs, plot.x_min, plot.x_max, plot.log_x, false, 9);
  l.y = make_axis(ys, plot.y_min, plot.y_max, plot.log_y, true, 6);

  const int th = text_height(l.tick_scale);
  int widest = 0;
  for (const auto& s : l.y.labels) widest = std::max(widest, text_width(s, l.tick_scale));
  l.top = 12 + (plot.title.empty() ? 0 : text_height(l.title_scale) + 12);
  l.left = 10 + (plot.y_label.empty() ? 0 : th + 10) + widest + 10;
  const int last_x = l.x.labels.empty() ? 0 : text_width(l.x.labels.back(), l.tick_scale);
  l.right = l.width - std::max(20, last_x / 2 + 6);
  l.bottom = l.height - (10 + th + 8 + (plot.x_label.empty() ? 0 : th + 10));
  return l;
}

std::vector<std::vector<Point>> polylines(const Series& series, const Layout& layout) {
  std::vector<std::vector<Point>> out;
  std::vector<Point> current;
  auto flush = [&] {
    if (current.size() >= 2) out.push_back(current);
    current.clear();
  };
  const std::size_t n = std::min(series.x.size(), series.y.size());
  bool have_prev = false;
  Point prev;
  for (std::size_t i = 0; i < n; ++i) {
    if (!layout.x.accepts(series.x[i]) || !layout.y.accepts(series.y[i])) {
      flush();
      have_prev = false;
      continue;
    }
    const Point p = layout.to_pixel(series.x[i], series.y[i]);
    if (have_prev) {
      Point a = prev, b = p;
      if (clip(a, b, layout.left, layout.top, layout.right, layout.bottom)) {
        if (current.empty()) current.push_back(a);
        current.push_back(b);
        if (b.x != p.x || b.y != p.y) flush();  // the curve leaves the area here
      } else {
        flush();
      }
    }
    prev = p;
    have_prev = true;
  }
  flush();
  return out;
}

std::vector<Point> marker_points(const Series& series, const Layout& layout) {
  std::vector<Point> out;
  const std::size_t n = std::min(series.x.size(), series.y.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!layout.x.accepts(series.x[i]) || !layout.y.accepts(series.y[i])) continue;
    const Point p = layout.to_pixel(series.x[i], series.y[i]);
    if (inside(p, layout)) out.push_back(p);
  }
  return out;
}

double hline_pixel(const HLine& line, const Layout& layout) {
  if (!layout.y.accepts(line.y)) return std::numeric_limits<double>::quiet_NaN();
  const double y = layout.to_pixel(layout.x.lo, line.y).y;
  if (y < layout.top - 1e-6 || y > layout.bottom + 1e-6) return std::numeric_limits<double>::quiet_NaN();
  return y;
}

std::vector<const Series*> legend_entries(const LinePlot& plot) {
  std::vector<const Series*> out;
  for (const auto& s : plot.series)
    if (!s.label.empty()) out.push_back(&s);
  return out;
}

}  // namespace lidarq::plot::detail
