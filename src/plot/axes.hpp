#pragma once
// What the PNG and SVG renderers share: axis ranges with nice ticks, the plot's pixel layout,
// and the series cut into drawable polylines (broken at NaN and at values a log axis cannot
// show, clipped to the plot area). Both outputs use this one layout, so they agree.

#include <string>
#include <vector>

#include "lidarq/plot.hpp"

namespace lidarq::plot::detail {

struct Axis {
  double lo = 0, hi = 1;  // data units
  bool log = false;
  std::vector<double> ticks;
  std::vector<std::string> labels;

  /// Whether `v` can be placed on this axis (finite; positive on a log axis).
  bool accepts(double v) const;
  /// `v` as a fraction of the axis, 0 at lo and 1 at hi.
  double unit(double v) const;
};

/// An axis over `values` (finite ones; positive for log), or over [min, max] where given.
/// Loose axes extend to the ticks around the data; tight ones end at the data.
Axis make_axis(const std::vector<double>& values, std::optional<double> min,
               std::optional<double> max, bool log, bool loose, int target_ticks);

struct Point {
  double x = 0, y = 0;
};

/// The plot area in pixels and the two axes.
struct Layout {
  int width = 0, height = 0;
  int left = 0, top = 0, right = 0, bottom = 0;  // plot area [left, right] x [top, bottom]
  Axis x, y;
  int tick_scale = 1, title_scale = 2;

  Point to_pixel(double xv, double yv) const;
};

/// The layout of `plot` (at least 120 x 80 pixels).
Layout make_layout(const LinePlot& plot);

/// The series as pixel polylines inside the plot area: a new polyline wherever a point cannot
/// be drawn or the curve leaves the area.
std::vector<std::vector<Point>> polylines(const Series& series, const Layout& layout);

/// The series' drawable points inside the plot area, for markers.
std::vector<Point> marker_points(const Series& series, const Layout& layout);

/// Where a horizontal line sits, in pixels, or NaN when it is off the axis.
double hline_pixel(const HLine& line, const Layout& layout);

/// The series that appear in the legend (those with a label).
std::vector<const Series*> legend_entries(const LinePlot& plot);

}  // namespace lidarq::plot::detail
