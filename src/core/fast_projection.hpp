#pragma once
// The fast projection: where each point lands, identical to the definition
// (core/project_points.hpp) but without its two double atan2 and hypot per point. The angles
// come from a float polynomial (8 points at a time with AVX2) whose error is bounded by
// kAngleMarginDeg; a point whose pixel coordinate lies within that error of a pixel edge, a
// field-of-view edge or the azimuth seam is recomputed by the definition, so no point can land
// in another pixel than the definition puts it in. Ranges are computed in double exactly as the
// definition computes them. With AVX2, 8 points at a time are decided in float first, with
// margins widened by float's roundings (decide8); the points inside those margins take the
// scalar rules above.

#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#endif

#include "lidarq/geometry.hpp"
#include "lidarq/point_cloud.hpp"
#include "lidarq/projection.hpp"

namespace lidarq::detail {

/// A bound on the error of fast_angles (degrees): tests/test_fast_projection.cpp checks the
/// measured error stays below half of it.
inline constexpr double kAngleMarginDeg = 1e-4;

/// Azimuth atan2(y, x) and elevation atan2(z, hypot(x, y)) of points [0, n), in radians,
/// within kAngleMarginDeg of the exact values (not defined at x = y = 0 for the azimuth).
void fast_angles(const float* x, const float* y, const float* z, std::size_t n, float* az,
                 float* el);

/// What happened to a run of points (ProjectionStats' counters before nearest-wins).
struct ClassifyCounts {
  uint64_t used = 0, out_of_fov = 0, invalid = 0;
  uint64_t exact = 0;  // points recomputed by the definition
};

/// The constants of one geometry (and ring mapping) for classify().
class FastProjection {
 public:
  /// `geometry` (and `rings`, when given) must be valid; both must outlive this.
  FastProjection(const ImageGeometry& geometry, const RingMapping* rings);

  /// Writes, for points [begin, end) of the cloud, code[i] (the pixel row * cols + col, or
  /// kOutOfFov / kInvalid) and range[i] (the range the image stores), exactly as exact_pixel
  /// would. az and el are scratch of the cloud's size. The cloud must have rings when a
  /// mapping was given.
  ClassifyCounts classify(const PointCloud& cloud, std::size_t begin, std::size_t end,
                          int32_t* code, float* range, float* az, float* el) const;

 private:
  // Inlined into classify's loop: called once a point, they are most of its cost.
  [[gnu::always_inline]] inline int row_of(std::size_t i, const PointCloud& cloud, float el,
                                           bool& sure) const;
  [[gnu::always_inline]] inline int col_of(float az, bool& sure) const;
  // decide8's thresholds, from the geometry; the constructor adds the beam table's bin_low and
  // bin_scale once it has them.
  void set_vector_bounds();
  // Point i by the scalar rules above (the definition where they are unsure): the code.
  int32_t decide(std::size_t i, const PointCloud& cloud, float range, float az, float el,
                 uint64_t& exact) const;
#if defined(__AVX2__) && defined(__FMA__)
  // Codes of 8 points whose rows come from elevation, decided in float vectors by the scalar
  // rules with margins widened by float's roundings (VectorBounds), or kPending for a lane
  // they leave undecided (near an edge, a beam bin without a row, NaN): `pending` gets those
  // lanes as bits. The scalar rules decide those.
  [[gnu::always_inline]] inline __m256i decide8(__m256 range, __m256 az, __m256 el,
                                                int& pending) const;
#endif

  const ImageGeometry& g_;
  const RingMapping* rings_;
  bool full_circle_;
  double col_scale_, col_margin_;  // pixel columns per degree; the error bound in columns
  double row_scale_, row_margin_;  // rows per degree (uniform rows); the bound in rows
  // Beam tables: the row of each bin of elevation, or -1 where a row edge is too near
  // (then edges_, the elevations halfway between beams, decide).
  std::vector<int16_t> bin_row_;
  std::vector<int32_t> bin_row32_;  // the same, for the vector path's gather
  double bin_low_ = 0, bin_scale_ = 0;
  std::vector<double> edges_;
  // decide8's constants, in radians and float, each threshold rounded to the safe side (a
  // point is called sure only if the exact value certainly is): see the constructor.
  struct VectorBounds {
    float el_out_hi, el_out_lo;    // beyond these the elevation is surely out of the field
    float el_sure_hi, el_sure_lo;  // strictly between these it is surely inside
    float row_base, row_scale, row_margin, row_frac_hi;  // uniform rows: (base - el) * scale
    float bin_low, bin_scale;                            // beam table: (el - low) * scale
    float az_max, az_min, turn;                          // the seam: az < az_min wraps by turn
    float col_scale, col_margin, col_inside_hi, col_frac_hi, col_out_hi;
  } vb_{};
};

}  // namespace lidarq::detail
