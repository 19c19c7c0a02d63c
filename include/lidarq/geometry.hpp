#pragma once
// The azimuth-elevation grid a frame is projected onto: how many rows and columns, which angles
// they cover, and (for sensors whose beams are not evenly spaced) the true angle of every row.

#include <vector>

#include "lidarq/result.hpp"

namespace lidarq {

/// An M x N range-image grid over a field of view, angles in degrees. Row 0 is the top
/// (el_max), column 0 is az_max and azimuth decreases to the right.
struct ImageGeometry {
  int rows = 64;
  int cols = 2048;
  double el_max_deg = 3.0;    // --fov-up
  double el_min_deg = -25.0;  // --fov-down
  double az_min_deg = -180.0;
  double az_max_deg = 180.0;
  /// Optional per-row beam elevation (size rows, strictly decreasing: row 0 highest). When
  /// set, a point's row is its nearest beam and the weights use these angles.
  std::vector<double> row_elevation_deg;

  double delta_el() const { return (el_max_deg - el_min_deg) / rows; }
  double delta_az() const { return (az_max_deg - az_min_deg) / cols; }
  /// True when the azimuth range closes on itself, so column N wraps to column 0.
  bool full_circle() const;
  /// The elevation of row u's centre (the table's entry when there is one).
  double row_angle(int u) const;
  /// The azimuth of column v's centre.
  double col_angle(int v) const { return az_max_deg - (v + 0.5) * delta_az(); }
  int pixels() const { return rows * cols; }
};

/// Checks that a geometry describes a non-empty grid over a non-empty field of view.
Status validate(const ImageGeometry& geometry);

}  // namespace lidarq
