#pragma once
// Simpler frame scores to compare the metric against: what the paper compares with (mean range
// variance per cell), density (returns, empty cells), mean intensity, and per-point outlier
// filters (ROR, DROR) turned into "fraction of the frame they would remove". Image baselines
// use the same range image and cells as the metric.
//
// Directions differ, so every value comes with anomaly_direction(): +1 when a higher value is
// more anomalous, -1 when lower is. anomaly_score() = direction * value is then "higher = more
// anomalous" for every baseline, the convention ROC curves want. (The metric itself is -1: a low
// score is anomalous, so its anomaly score is -s.)

#include <cstdint>
#include <string>
#include <vector>

#include "lidarq/metric.hpp"
#include "lidarq/point_cloud.hpp"
#include "lidarq/range_image.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

enum class Baseline {
  range_variance,       // mean over occupied cells of the cells' range variance       (+1)
  valid_pixels,         // pixels with a return                                         (-1)
  empty_cell_fraction,  // cells with no return / all cells                             (+1)
  mean_intensity,       // mean intensity over pixels with a return                     (-1)
  ror_removed,          // fraction of points radius outlier removal would remove       (+1)
  dror_removed,         // fraction of points DROR (Charron et al. 2018) would remove   (+1)
};

const char* to_string(Baseline b);
std::vector<Baseline> baselines();
/// +1 when a higher value means more anomalous, -1 when a lower one does.
double anomaly_direction(Baseline b);

/// Radius outlier removal: a point with fewer than `min_neighbors` other points within
/// `radius_m` is removed.
struct RorParams {
  double radius_m = 0.5;
  int min_neighbors = 3;
};

/// Dynamic radius outlier removal (Charron, Phillips and Waslander, "De-noising of Lidar Point
/// Clouds Corrupted by Snowfall", CRV 2018): the radius grows with the point's range r,
/// R = max(radius_min, beta * r * angular_resolution), so sparse far points are not removed
/// just for being far.
struct DrorParams {
  double radius_min_m = 0.04;
  double beta = 3.0;                      // the paper's multiplier
  double angular_resolution_deg = 0.176;  // horizontal resolution (360 / 2048); set it from the
                                          // geometry: ImageGeometry::delta_az()
  int min_neighbors = 3;
};

/// The outcome of an outlier filter.
struct OutlierResult {
  std::vector<uint8_t> removed;  // per input point: 1 if the filter removes it
  uint64_t removed_count = 0;
  /// removed_count / points (0 for an empty cloud).
  double fraction = 0.0;
};

/// Runs ROR on the cloud (a voxel hash grid, voxel = radius; memory linear in the points).
Result<OutlierResult> radius_outlier_removal(const PointCloud& cloud, const RorParams& params);
/// Runs DROR on the cloud (voxel hash grids at a few sizes, each query uses the smallest voxel
/// at least its radius; memory linear in the points per level, at most 12 levels).
Result<OutlierResult> dynamic_radius_outlier_removal(const PointCloud& cloud,
                                                     const DrorParams& params);

/// Every baseline of one frame.
struct BaselineScores {
  double range_variance = 0.0;  // NaN when no cell is occupied
  double valid_pixels = 0.0;
  double empty_cell_fraction = 0.0;
  double mean_intensity = 0.0;  // NaN when no pixel has a return
  double ror_removed = 0.0;
  double dror_removed = 0.0;

  double value(Baseline b) const;
  /// direction * value: higher = more anomalous.
  double anomaly_score(Baseline b) const { return anomaly_direction(b) * value(b); }
};

/// The image baselines (range variance, valid pixels, empty cells, mean intensity) on the
/// metric's cells; the outlier fields are left 0.
Result<BaselineScores> image_baselines(const RangeImage& image, const MetricConfig& config);

/// Every baseline: the image ones on `image`, the filters on `cloud` (the cloud the image was
/// projected from).
Result<BaselineScores> compute_baselines(const PointCloud& cloud, const RangeImage& image,
                                         const MetricConfig& config, const RorParams& ror = {},
                                         const DrorParams& dror = {});

}  // namespace lidarq
