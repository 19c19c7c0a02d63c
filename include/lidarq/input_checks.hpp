#pragma once
// Checks that an input is what the setup assumes: a confident score of the wrong data is worse
// than none. Each finding is a FrameWarning (its kind stable, for records and for printing one
// stderr line per kind per run); the thresholds are documented in docs/METRIC.md section 9.
// frame_image runs them on every cloud, so the CLI, the replay and the bindings report the same.
//
// Kinds:
//   no_intensity           the file has no intensity field (read as 0)
//   constant_intensity     every point has the same intensity (all zero included)
//   out_of_fov             more than 10 % of the points lie outside the field of view
//   grid_finer_than_sensor more image columns than the sensor has returns per beam, or more
//                          rows than beams (most rows between the lowest and highest beam empty)
//   ring_elevation_spread  a row's (or ring's) elevations spread far more than one beam: several
//                          beams share a row (wrong --sensor), or points not in the sensor frame
//   bin_layout             values that look like float64 read as float32, or 5 floats a point
//                          read as 4

#include <vector>

#include "lidarq/frame_setup.hpp"
#include "lidarq/frame_warning.hpp"
#include "lidarq/point_cloud.hpp"
#include "lidarq/point_rows.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/projector.hpp"
#include "lidarq/result.hpp"

namespace lidarq {

/// What the elevation and azimuth checks measured, for tests and docs/METRIC.md.
struct BeamStats {
  /// Median over rows of the median |elevation step| between azimuth-neighbouring points of a
  /// row, in beam spacings: ~0 when a row holds one beam, ~0.3+ when it holds several.
  double row_elevation_step = 0;
  /// Returns per beam over the image's azimuth span, from the median azimuth step of a row.
  double returns_per_beam = 0;
  /// With rings: the vertical offset (m) of the points' origin from the sensor's, fitted from
  /// how each ring's elevation changes with range (median over rings); 0 in the sensor frame.
  double origin_offset_m = 0;
  int rows_measured = 0;   // rows with enough points for the two row statistics
  /// Rows from the lowest to the highest one with enough points, and how many of them have
  /// enough: a grid with more rows than the sensor has beams leaves most of the span empty.
  int rows_spanned = 0;
  int rows_with_points = 0;
  int rings_measured = 0;  // rings with enough points for the offset
};
/// Measures a cloud's beam structure under a geometry (rows by nearest beam elevation). With
/// `landing`, where a Projector just put this cloud's points under this geometry (rows from
/// elevation), the rows are their pixels' and the angles the projection's: no angle is
/// computed again, and only a point within 1e-4 degrees of a row edge can be counted in
/// another row than without (tests/test_input_checks.cpp compares the two).
BeamStats measure_beams(const PointCloud& cloud, const ImageGeometry& geometry,
                        const PointLanding* landing = nullptr);

/// Every warning for a cloud (in the sensor frame) projected under `setup` with `stats`;
/// `landing`, when given, as measure_beams takes it.
std::vector<FrameWarning> check_cloud(const PointCloud& cloud, const FrameSetup& setup,
                                      const ProjectionStats& stats,
                                      const PointLanding* landing = nullptr);
/// check_cloud of points in rows (a NumPy array scored in place): what it gives for a
/// PointCloud holding the same values.
std::vector<FrameWarning> check_cloud(const PointRows& points, const FrameSetup& setup,
                                      const ProjectionStats& stats);

/// An error when the intensity term is on (gamma_ref set) and the cloud has no intensity field,
/// or a constant one that --intensity-field did not name; ok otherwise.
Status check_intensity(const PointCloud& cloud, const FrameSetup& setup);
/// check_intensity of points in rows.
Status check_intensity(const PointRows& points, const FrameSetup& setup);

}  // namespace lidarq
