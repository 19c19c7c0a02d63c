#pragma once
// A frame projected onto its grid: per pixel the nearest return's range and intensity.

#include <vector>

#include "lidarq/geometry.hpp"

namespace lidarq {

/// The band of ranges (metres) a return must lie in to count (docs/METRIC.md §1): any range a
/// LiDAR measures with two orders of magnitude to spare, and narrow enough that the float32
/// sums of every backend (squares of centred ranges, pair products of up to 2^24 pixels) can
/// neither overflow nor underflow. A range outside it, NaN or infinite is no return.
inline constexpr float kMinRange = 1e-3f;
inline constexpr float kMaxRange = 1e5f;
/// Intensities beyond this magnitude (or not finite) are corrupt: no sensor's scale comes near
/// it, and 2^24 of them still sum to a finite float. A cell holding one has a NaN mean intensity.
inline constexpr float kMaxIntensity = 1e30f;

/// True when `r` is a return: finite and within [kMinRange, kMaxRange] (false for NaN).
constexpr bool valid_range(float r) { return r >= kMinRange && r <= kMaxRange; }
/// True when `g` is an intensity a cell's mean may use: |g| <= kMaxIntensity (false for NaN).
constexpr bool valid_intensity(float g) { return g >= -kMaxIntensity && g <= kMaxIntensity; }

/// Row-major M x N image; range 0 (or any range outside
/// [kMinRange, kMaxRange]) means "no return". The geometry says what angles the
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
    im.reset(g);
    return im;
  }
  /// Makes this image empty(g) in place, its memory kept: a recycled frame's image.
  void reset(const ImageGeometry& g) {
    geometry = g;
    range.assign(static_cast<std::size_t>(g.pixels()), 0.0f);
    intensity.assign(static_cast<std::size_t>(g.pixels()), 0.0f);
  }
};

}  // namespace lidarq
