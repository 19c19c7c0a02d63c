#pragma once
// The per-cell pieces of Moran's I that the cpu scorer computes outside the band GEMM: a
// cell's counts and means, its centred column, and the pair sums of cells too sparse (or too
// nearly full) for a GEMM column to pay.

#include <cstdint>
#include <vector>

#include "cpu/band_weights.hpp"

namespace lidarq::cpu {

/// One a x b cell of a range image: its top-left pixel and the image's row stride.
struct CellView {
  const float* range = nullptr;
  const float* intensity = nullptr;
  int stride = 0;
  int rows = 0;  // a
  int cols = 0;  // b
  float range_at(int du, int dv) const { return range[du * stride + dv]; }
};

/// What one pass over a cell's valid pixels (valid_range) gives; the mean intensity is NaN when
/// one of them has a corrupt intensity (!valid_intensity).
struct CellStats {
  int n = 0;
  double mean_range = 0.0;
  double mean_intensity = 0.0;
  bool all_equal = true;  // every valid range is the same float
};
CellStats cell_stats(const CellView& cell);

/// Writes the centred ranges r - mean (0 where no return) in pixel order du * b + dv and
/// returns sum (r - mean)^2 in double.
double centred_column(const CellView& cell, double mean, float* z);
/// sum (r - mean)^2 over the valid pixels, in double.
double centred_sum_squares(const CellView& cell, double mean);
/// Writes 1 where a pixel has a return, else 0.
void mask_column(const CellView& cell, float* m);

/// Pixels of a cell by index du * b + dv, with their centred range (valid pixels) or without
/// (invalid ones).
struct PixelList {
  std::vector<int> index;
  std::vector<double> z;
  void clear() { index.clear(); z.clear(); }
  int size() const { return static_cast<int>(index.size()); }
};
/// The cell's valid pixels with z = r - mean; returns sum z^2.
double valid_pixels(const CellView& cell, double mean, PixelList& out);
/// The cell's pixels without a return (z left empty).
void invalid_pixels(const CellView& cell, PixelList& out);

struct PairSums {
  double numerator = 0.0;   // sum_{i != j} w_ij z_i z_j
  double weight_sum = 0.0;  // sum_{i != j} w_ij
};
/// Both sums over every pair of `valid`.
PairSums direct_pairs(const BandWeights& w, const PixelList& valid);
/// W of a cell whose pixels without a return are `invalid`: the full cell's total less the
/// pairs that touch them, O(k^2) for k such pixels.
double weight_sum_without(const BandWeights& w, const PixelList& invalid);

/// sum x_i y_i over p floats, accumulated in double.
double dot_double(const float* x, const float* y, int p);

}  // namespace lidarq::cpu
