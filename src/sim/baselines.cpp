// The image baselines, computed on the metric's own cells, and the table of directions.

#include "lidarq/baselines.hpp"

#include <cmath>
#include <limits>

#include "core/image_checks.hpp"

namespace lidarq {

const char* to_string(Baseline b) {
  switch (b) {
    case Baseline::range_variance: return "range_variance";
    case Baseline::valid_pixels: return "valid_pixels";
    case Baseline::empty_cell_fraction: return "empty_cell_fraction";
    case Baseline::mean_intensity: return "mean_intensity";
    case Baseline::ror_removed: return "ror_removed";
    case Baseline::dror_removed: return "dror_removed";
  }
  return "unknown";
}

std::vector<Baseline> baselines() {
  return {Baseline::range_variance, Baseline::valid_pixels, Baseline::empty_cell_fraction,
          Baseline::mean_intensity, Baseline::ror_removed,  Baseline::dror_removed};
}

// Range variance: the paper's Fig. "range variance" shows it peaking under EMI. Returns and
// intensity: weather removes returns and dims them (the paper's 1550 nm rain), although
// interference adds returns; one direction has to be chosen and loss is the common case.
double anomaly_direction(Baseline b) {
  switch (b) {
    case Baseline::valid_pixels:
    case Baseline::mean_intensity: return -1.0;
    case Baseline::range_variance:
    case Baseline::empty_cell_fraction:
    case Baseline::ror_removed:
    case Baseline::dror_removed: return 1.0;
  }
  return 1.0;
}

double BaselineScores::value(Baseline b) const {
  switch (b) {
    case Baseline::range_variance: return range_variance;
    case Baseline::valid_pixels: return valid_pixels;
    case Baseline::empty_cell_fraction: return empty_cell_fraction;
    case Baseline::mean_intensity: return mean_intensity;
    case Baseline::ror_removed: return ror_removed;
    case Baseline::dror_removed: return dror_removed;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

Result<BaselineScores> image_baselines(const RangeImage& image, const MetricConfig& config) {
  LIDARQ_TRY(check_image(image, config));
  const GridShape grid = grid_shape(config, image.geometry);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double variance_sum = 0.0, intensity_sum = 0.0;
  int64_t occupied = 0, valid = 0;
  for (int cu = 0; cu < grid.rows; ++cu) {
    for (int cv = 0; cv < grid.cols; ++cv) {
      // Two passes over the cell (mean, then squared deviations): exact enough in double.
      int64_t n = 0;
      double sum = 0.0;
      for (int u = cu * grid.cell_rows; u < (cu + 1) * grid.cell_rows; ++u)
        for (int v = cv * grid.cell_cols; v < (cv + 1) * grid.cell_cols; ++v)
          if (image.range_at(u, v) > 0.0f) {
            ++n;
            sum += image.range_at(u, v);
            intensity_sum += image.intensity_at(u, v);
          }
      if (n == 0) continue;
      const double mean = sum / double(n);
      double squares = 0.0;
      for (int u = cu * grid.cell_rows; u < (cu + 1) * grid.cell_rows; ++u)
        for (int v = cv * grid.cell_cols; v < (cv + 1) * grid.cell_cols; ++v)
          if (image.range_at(u, v) > 0.0f) squares += std::pow(image.range_at(u, v) - mean, 2);
      variance_sum += squares / double(n);
      ++occupied;
      valid += n;
    }
  }
  BaselineScores s;
  s.range_variance = occupied ? variance_sum / double(occupied) : nan;
  s.valid_pixels = double(valid);
  s.empty_cell_fraction = 1.0 - double(occupied) / double(grid.cells());
  s.mean_intensity = valid ? intensity_sum / double(valid) : nan;
  return s;
}

Result<BaselineScores> compute_baselines(const PointCloud& cloud, const RangeImage& image,
                                         const MetricConfig& config, const RorParams& ror,
                                         const DrorParams& dror) {
  auto s = image_baselines(image, config);
  if (!s) return s.error();
  auto r = radius_outlier_removal(cloud, ror);
  if (!r) return r.error();
  auto d = dynamic_radius_outlier_removal(cloud, dror);
  if (!d) return d.error();
  s->ror_removed = r->fraction;
  s->dror_removed = d->fraction;
  return s;
}

}  // namespace lidarq
