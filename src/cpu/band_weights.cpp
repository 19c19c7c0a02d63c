#include "cpu/band_weights.hpp"

#include <algorithm>
#include <cmath>

#include "cpu/thread_pool.hpp"

namespace lidarq::cpu {
namespace {

// Row spacings equal to far below the metric's tolerance: without an elevation table the bands
// differ only by the rounding of el_max - (u + 0.5) * delta_el. Consecutive spacings, relative
// to each other: a table is strictly decreasing, so every difference of two rows is a sum of
// same-signed spacings and agrees as closely.
bool same_rows(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) return false;
  for (std::size_t i = 1; i < x.size(); ++i) {
    const double dx = x[i] - x[i - 1], dy = y[i] - y[i - 1];
    if (std::abs(dx - dy) > 1e-12 * std::max(std::abs(dx), std::abs(dy))) return false;
  }
  return true;
}

bool same_cols(const std::vector<double>& x, const std::vector<double>& y) {
  for (std::size_t i = 0; i < x.size(); ++i)
    if (std::abs(x[i] - y[i]) > 1e-12 * std::max(std::abs(x[i]), std::abs(y[i]))) return false;
  return true;
}

// At most this many (geometry, cell size) entries are kept; older ones are dropped.
constexpr std::size_t kEntries = 4;

std::unique_ptr<BandWeights> band_tables(const ImageGeometry& g, int a, int b, int band) {
  auto w = std::make_unique<BandWeights>();
  w->cell_rows = a;
  w->cell_cols = b;
  w->row_angle.resize(static_cast<std::size_t>(a));
  for (int i = 0; i < a; ++i) w->row_angle[static_cast<std::size_t>(i)] = g.row_angle(band * a + i);
  w->col_sq.resize(static_cast<std::size_t>(b));
  for (int k = 0; k < b; ++k) {
    const double d = g.col_angle(0) - g.col_angle(k);
    w->col_sq[static_cast<std::size_t>(k)] = d * d;
  }
  return w;
}

// Fills the matrix and the full-cell sums, columns split over the pool. Only for cells of at
// most kMaxMatrixPixels pixels: larger ones never use either (cpu_scorer visits their pairs),
// and their O(p^2) row sums took seconds (128 x 512 cells: 4.3 s a frame).
void build_matrix(BandWeights& w, ThreadPool& pool) {
  const int b = w.cell_cols, p = w.pixels();
  w.row_sum.assign(static_cast<std::size_t>(p), 0.0);
  w.matrix.resize(p, p);
  pool.run(p, [&](int j, int) {
    const int du_j = j / b, dv_j = j % b;
    double sum = 0.0;
    for (int i = 0; i < p; ++i) {
      const double v = i == j ? 0.0 : w.weight(i / b, i % b, du_j, dv_j);
      w.matrix(i, j) = static_cast<float>(v);
      sum += v;
    }
    w.row_sum[static_cast<std::size_t>(j)] = sum;  // symmetric: column sum = row sum
  });
  w.total = 0.0;
  for (double s : w.row_sum) w.total += s;
}

}  // namespace

bool same_geometry(const ImageGeometry& x, const ImageGeometry& y) {
  return x.rows == y.rows && x.cols == y.cols && x.el_max_deg == y.el_max_deg &&
         x.el_min_deg == y.el_min_deg && x.az_min_deg == y.az_min_deg &&
         x.az_max_deg == y.az_max_deg && x.row_elevation_deg == y.row_elevation_deg;
}

const std::vector<const BandWeights*>& WeightCache::bands(const ImageGeometry& geometry,
                                                          const MetricConfig& config,
                                                          ThreadPool& pool) {
  const int a = config.cell_rows, b = config.cell_cols;
  for (std::size_t e = 0; e < entries_.size(); ++e) {
    if (entries_[e].cell_rows == a && entries_[e].cell_cols == b &&
        same_geometry(entries_[e].geometry, geometry)) {
      std::rotate(entries_.begin() + static_cast<std::ptrdiff_t>(e),
                  entries_.begin() + static_cast<std::ptrdiff_t>(e) + 1, entries_.end());
      return entries_.back().per_band;
    }
  }
  if (entries_.size() >= kEntries) entries_.erase(entries_.begin());
  Entry entry;
  entry.geometry = geometry;
  entry.cell_rows = a;
  entry.cell_cols = b;
  const int bands = geometry.rows / a;
  for (int band = 0; band < bands; ++band) {
    auto tables = band_tables(geometry, a, b, band);
    const BandWeights* match = nullptr;
    for (const auto& d : entry.distinct)
      if (same_rows(d->row_angle, tables->row_angle) && same_cols(d->col_sq, tables->col_sq))
        match = d.get();
    if (!match) {
      if (tables->pixels() <= kMaxMatrixPixels) build_matrix(*tables, pool);
      entry.distinct.push_back(std::move(tables));
      match = entry.distinct.back().get();
    }
    entry.per_band.push_back(match);
  }
  entries_.push_back(std::move(entry));
  return entries_.back().per_band;
}

}  // namespace lidarq::cpu
