#pragma once
// The inverse-square weights of one row band of cells. Every cell of a band has the same pixel
// offsets and the same row angles, so the weight between two of its pixels depends only on
// their offsets: one p x p matrix (p = a*b pixels, zero diagonal) serves the whole band.

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "lidarq/geometry.hpp"
#include "lidarq/metric.hpp"

namespace lidarq::cpu {

class ThreadPool;

/// Weights of a band's a x b cells; pixel (du, dv) of a cell has index du * b + dv.
struct BandWeights {
  int cell_rows = 0;
  int cell_cols = 0;
  // a: row_angle(u0 + i), the band's row angles. Not an a x a table of squared differences: a
  // 16384 x 1 cell would make that 2 GiB; one subtraction a weight is nothing beside its division.
  std::vector<double> row_angle;
  std::vector<double> col_sq;   // b: (k * delta_az)^2 for a column offset k
  // The GEMM's tables, only for cells of at most kMaxMatrixPixels pixels (the only ones that
  // take the GEMM); larger cells visit their pairs directly and need neither.
  Eigen::MatrixXf matrix;       // p x p float weights, zero diagonal
  std::vector<double> row_sum;  // p: sum_j w_ij of a full cell, in double
  double total = 0.0;           // sum over all i != j of a full cell

  int pixels() const { return cell_rows * cell_cols; }
  bool has_matrix() const { return matrix.size() > 0; }
  /// w_ij between pixels i != j (index du * b + dv): the matrix's float where there is one (a
  /// load instead of a division; its rounding is far below the metric's tolerance).
  double at(int i, int j) const {
    // The matrix is exactly symmetric; (j, i) walks down column i when j is the inner loop.
    if (has_matrix()) return matrix(j, i);
    return weight(i / cell_cols, i % cell_cols, j / cell_cols, j % cell_cols);
  }
  /// w_ij in double between pixels (du_i, dv_i) and (du_j, dv_j), which must differ.
  double weight(int du_i, int dv_i, int du_j, int dv_j) const {
    const int dv = dv_i > dv_j ? dv_i - dv_j : dv_j - dv_i;
    // The same subtraction of row angles the reference makes.
    const double del = row_angle[static_cast<std::size_t>(du_i)] - row_angle[static_cast<std::size_t>(du_j)];
    return 1.0 / (col_sq[static_cast<std::size_t>(dv)] + del * del);
  }
};

/// True when two geometries put the same grid at the same angles (so they share weights).
bool same_geometry(const ImageGeometry& x, const ImageGeometry& y);

/// Cells above this many pixels get no matrix (it would take 4 p^2 bytes): all their pairs are
/// visited directly. 4096 (64 x 64) is a 64 MiB matrix.
inline constexpr int kMaxMatrixPixels = 4096;

/// The weights of every band, kept across frames for the few most recent (geometry, cell size)
/// pairs; bands whose row spacings agree share one matrix (always so without an elevation
/// table), so a steady stream of frames builds nothing.
class WeightCache {
 public:
  /// One entry per band of the grid, row-major; built on first use with `pool`.
  const std::vector<const BandWeights*>& bands(const ImageGeometry& geometry,
                                               const MetricConfig& config, ThreadPool& pool);

 private:
  struct Entry {
    ImageGeometry geometry;
    int cell_rows = 0;
    int cell_cols = 0;
    std::vector<std::unique_ptr<BandWeights>> distinct;
    std::vector<const BandWeights*> per_band;
  };
  std::vector<Entry> entries_;  // least recently used first
};

}  // namespace lidarq::cpu
