#pragma once
// A frame projected onto its grid: per pixel the nearest return's range and intensity.

#include <vector>

#include "lidarq/geometry.hpp"

namespace lidarq {

/// Row-major M x N image; range 0 means "no return". The geometry says what angles the
/// pixels stand for (the inverse-square weights need them).
struct RangeImage {
  ImageGeometry geometry;
  std::vector<float> range;
  std::vector<float> intensity;

  int rows() const { return geometry.rows; }
  int cols() const { return geometry.cols; }
  float range_at(int u, int v) const { return range[static_cast<std::size_t>(u) * geometry.cols + v]; }
  float intensity_at(int u, int v) const {
    return intensity[static_cast<std::size_t>(u) * geometry.cols + v];
  }

  /// An image of the geometry's size with no returns.
  static RangeImage empty(const ImageGeometry& g) {
    RangeImage im;
    im.geometry = g;
    im.range.assign(static_cast<std::size_t>(g.pixels()), 0.0f);
    im.intensity.assign(static_cast<std::size_t>(g.pixels()), 0.0f);
    return im;
  }
};

}  // namespace lidarq
