#include "core/fast_projection.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#define LIDARQ_FAST_PROJECTION_AVX2 1
#endif

#include "core/project_points.hpp"

namespace lidarq::detail {

namespace {

// atan(a) ~ a * P(a^2) on [0, 1]: a weighted least-squares fit, 3.8e-8 rad at most in exact
// arithmetic, 1.3e-7 rad evaluated in float.
constexpr float kAtan[8] = {0.999999327698359f,   -0.3332984067882241f, 0.19946401964626123f,
                            -0.13908011007224985f, 0.0964095825133449f,  -0.055898737390221526f,
                            0.0218552457813304f,   -0.004052795524122216f};
constexpr float kHalfPi = static_cast<float>(std::numbers::pi / 2);
constexpr float kPi = static_cast<float>(std::numbers::pi);

// atan2(y, x) for x >= 0... any sign, from the octant reduction a = min/max in [0, 1].
float atan2_scalar(float y, float x) {
  const float ax = std::fabs(x), ay = std::fabs(y);
  const float a = std::min(ax, ay) / std::max(ax, ay);
  const float s = a * a;
  float p = kAtan[7];
  for (int k = 6; k >= 0; --k) p = p * s + kAtan[k];
  float t = p * a;
  if (ay > ax) t = kHalfPi - t;
  if (x < 0) t = kPi - t;
  return std::signbit(y) ? -t : t;
}

#ifdef LIDARQ_FAST_PROJECTION_AVX2
__m256 atan2_avx2(__m256 y, __m256 x) {
  const __m256 sign = _mm256_set1_ps(-0.0f);
  const __m256 ax = _mm256_andnot_ps(sign, x), ay = _mm256_andnot_ps(sign, y);
  const __m256 a = _mm256_div_ps(_mm256_min_ps(ax, ay), _mm256_max_ps(ax, ay));
  const __m256 s = _mm256_mul_ps(a, a);
  __m256 p = _mm256_set1_ps(kAtan[7]);
  for (int k = 6; k >= 0; --k) p = _mm256_fmadd_ps(p, s, _mm256_set1_ps(kAtan[k]));
  __m256 t = _mm256_mul_ps(p, a);
  t = _mm256_blendv_ps(t, _mm256_sub_ps(_mm256_set1_ps(kHalfPi), t),
                       _mm256_cmp_ps(ay, ax, _CMP_GT_OQ));
  t = _mm256_blendv_ps(t, _mm256_sub_ps(_mm256_set1_ps(kPi), t),
                       _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_LT_OQ));
  return _mm256_xor_ps(t, _mm256_and_ps(y, sign));
}

// Azimuth and elevation of 8 points: fast_angles' vector body, shared with classify so that
// the bound its test measures is the bound classify relies on.
inline void angles_avx2(__m256 vx, __m256 vy, __m256 vz, __m256& az, __m256& el) {
  az = atan2_avx2(vy, vx);
  const __m256 h = _mm256_sqrt_ps(_mm256_fmadd_ps(vx, vx, _mm256_mul_ps(vy, vy)));
  el = atan2_avx2(vz, h);
}

// The definition's float(sqrt(x*x + y*y + z*z)) in double, four points at a time.
__m128 range_avx2(__m128 x, __m128 y, __m128 z) {
  const __m256d dx = _mm256_cvtps_pd(x), dy = _mm256_cvtps_pd(y), dz = _mm256_cvtps_pd(z);
  const __m256d r2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                                   _mm256_mul_pd(dz, dz));
  return _mm256_cvtpd_ps(_mm256_sqrt_pd(r2));
}
#endif

float range_scalar(float fx, float fy, float fz) {
  const double x = fx, y = fy, z = fz;
  return static_cast<float>(std::sqrt(x * x + y * y + z * z));
}

// Whether floor(t) is certain, t being within `margin` of the exact coordinate.
bool clear_of_edge(double t, double margin) {
  const double f = t - std::floor(t);
  return f > margin && f < 1.0 - margin;
}

// Bins narrow enough that ~0.6 % of points fall in one an edge makes undecided (those go the
// scalar way); the table (128 kB of int32, read by gather) stays in L2.
constexpr int kElevationBins = 32768;

}  // namespace

void fast_angles(const float* x, const float* y, const float* z, std::size_t n, float* az,
                 float* el) {
  std::size_t i = 0;
#ifdef LIDARQ_FAST_PROJECTION_AVX2
  for (; i + 8 <= n; i += 8) {
    const __m256 vx = _mm256_loadu_ps(x + i), vy = _mm256_loadu_ps(y + i),
                 vz = _mm256_loadu_ps(z + i);
    __m256 a, e;
    angles_avx2(vx, vy, vz, a, e);
    _mm256_storeu_ps(az + i, a);
    _mm256_storeu_ps(el + i, e);
  }
#endif
  for (; i < n; ++i) {
    az[i] = atan2_scalar(y[i], x[i]);
    el[i] = atan2_scalar(z[i], std::sqrt(x[i] * x[i] + y[i] * y[i]));
  }
}

FastProjection::FastProjection(const ImageGeometry& geometry, const RingMapping* rings)
    : g_(geometry), rings_(rings), full_circle_(geometry.full_circle()) {
  col_scale_ = g_.cols / (g_.az_max_deg - g_.az_min_deg);
  // The double arithmetic after the angle (here and in the definition) adds ~1e-13 columns.
  col_margin_ = kAngleMarginDeg * col_scale_ + 1e-9;
  row_scale_ = g_.rows / (g_.el_max_deg - g_.el_min_deg);
  row_margin_ = kAngleMarginDeg * row_scale_ + 1e-9;
  set_vector_bounds();
  if (rings_ || g_.row_elevation_deg.empty()) return;
  const auto& t = g_.row_elevation_deg;
  for (std::size_t u = 1; u < t.size(); ++u) edges_.push_back((t[u - 1] + t[u]) / 2);
  // A bin is decided when no edge lies within a bin's width (the slack of computing the bin)
  // plus the angle's error of it.
  bin_low_ = g_.el_min_deg;
  const double width = (g_.el_max_deg - g_.el_min_deg) / kElevationBins;
  bin_scale_ = 1.0 / width;
  // In radians for decide8, whose float bin is off from this one by float's roundings: of
  // bin_low (relative 2^-24: many bins where the span is narrow against |el_min|), of
  // el - bin_low and of the scale and the product (2 * kElevationBins * 2^-24 bins). The
  // table widens each bin's window by twice their sum in degrees, beyond the whole bin it
  // allows for the index's rounding, so a bin both paths call decided holds one row.
  vb_.bin_low = static_cast<float>(bin_low_ / kDeg);
  vb_.bin_scale = static_cast<float>(bin_scale_ * kDeg);
  const double span = g_.el_max_deg - g_.el_min_deg;
  const double float_slack =
      2 * ((std::abs(bin_low_) + span + 2 * kAngleMarginDeg) * 0x1p-24 + 2 * kElevationBins * 0x1p-24 * width);
  bin_row_.resize(kElevationBins);
  bin_row32_.resize(kElevationBins);
  for (int b = 0; b < kElevationBins; ++b) {
    const double lo = bin_low_ + (b - 1) * width - kAngleMarginDeg - float_slack;
    const double hi = bin_low_ + (b + 2) * width + kAngleMarginDeg + float_slack;
    // Rows count down from the top: the row of elevation e is the number of edges above it.
    const auto above_hi = std::count_if(edges_.begin(), edges_.end(), [&](double e) { return e > hi; });
    const auto above_lo = std::count_if(edges_.begin(), edges_.end(), [&](double e) { return e > lo; });
    bin_row_[static_cast<std::size_t>(b)] =
        above_hi == above_lo ? static_cast<int16_t>(above_hi) : int16_t{-1};
    bin_row32_[static_cast<std::size_t>(b)] = bin_row_[static_cast<std::size_t>(b)];
  }
}

// decide8 computes in float what row_of and col_of compute in double, from the same fast
// angles (in radians). Its values differ from the exact ones by the fast angle's error
// (kAngleMarginDeg) plus float's: every constant and every operation on an angle of at most
// 2 pi rounds by at most 2 pi * 2^-24 (a subtraction from a constant, the seam's wrap by a
// rounded 2 pi: six such roundings bound it), and a product of a rounded scale by a value
// below N rounds by N * 2^-23 at most. Margins are twice that sum, and every threshold is
// rounded towards the side that leaves a point undecided, so a lane is only decided where
// the exact value is certainly on the side it is called on. Undecided lanes go the scalar way
// (double, the definition's margins), so the float path changes no pixel, only how many
// points the scalar rules see.
void FastProjection::set_vector_bounds() {
  using std::nextafter;
  constexpr double kRad = 1 / kDeg;  // radians a degree: the definition's kDeg inverted
  const auto up = [](double v) {
    const float f = static_cast<float>(v);
    return static_cast<double>(f) >= v ? f : nextafter(f, INFINITY);
  };
  const auto down = [](double v) {
    const float f = static_cast<float>(v);
    return static_cast<double>(f) <= v ? f : nextafter(f, -INFINITY);
  };
  const double angle_err = kAngleMarginDeg * kRad + 6 * 2 * std::numbers::pi * 0x1p-24;
  const double margin = 2 * angle_err;  // radians
  VectorBounds& b = vb_;
  const double el_max = g_.el_max_deg * kRad, el_min = g_.el_min_deg * kRad;
  b.el_out_hi = up(el_max + margin);
  b.el_out_lo = down(el_min - margin);
  b.el_sure_hi = down(el_max - margin);
  b.el_sure_lo = up(el_min + margin);
  const double rows_per_rad = row_scale_ / kRad;
  b.row_base = static_cast<float>(el_max);
  b.row_scale = static_cast<float>(rows_per_rad);
  const double row_margin = margin * rows_per_rad + 2 * g_.rows * 0x1p-23;
  b.row_margin = up(row_margin);
  b.row_frac_hi = down(1.0 - row_margin);
  const double cols_per_rad = col_scale_ / kRad;
  b.az_max = static_cast<float>(g_.az_max_deg * kRad);
  b.az_min = static_cast<float>(g_.az_min_deg * kRad);
  b.turn = static_cast<float>(2 * std::numbers::pi);
  b.col_scale = static_cast<float>(cols_per_rad);
  const double col_margin = margin * cols_per_rad + 2 * 2 * g_.cols * 0x1p-23;
  b.col_margin = up(col_margin);
  b.col_inside_hi = down(g_.cols - col_margin);
  b.col_frac_hi = down(1.0 - col_margin);
  b.col_out_hi = up(g_.cols + col_margin);
}

inline int FastProjection::row_of(std::size_t i, const PointCloud& cloud, float el_rad,
                           bool& sure) const {
  if (rings_) {
    const std::size_t ring = cloud.ring[i];
    const auto& table = rings_->ring_to_row;
    if (ring >= table.size()) return kInvalid;
    return table[ring] < 0 ? kOutOfFov : table[ring];
  }
  const double el = static_cast<double>(el_rad) * kDeg;
  if (el > g_.el_max_deg + kAngleMarginDeg || el < g_.el_min_deg - kAngleMarginDeg)
    return kOutOfFov;
  if (!(el < g_.el_max_deg - kAngleMarginDeg && el > g_.el_min_deg + kAngleMarginDeg)) {
    sure = false;
    return 0;
  }
  if (edges_.empty() && g_.row_elevation_deg.empty()) {
    const double s = (g_.el_max_deg - el) * row_scale_;
    if (!clear_of_edge(s, row_margin_)) sure = false;
    return std::min(static_cast<int>(s), g_.rows - 1);
  }
  if (edges_.empty()) return 0;  // a one-beam table: every elevation in the field is row 0
  const auto b = std::clamp(static_cast<int>((el - bin_low_) * bin_scale_), 0, kElevationBins - 1);
  const int row = bin_row_[static_cast<std::size_t>(b)];
  if (row >= 0) return row;
  // Near an edge: the edges are decreasing; the row is how many lie above el.
  const auto it = std::lower_bound(edges_.begin(), edges_.end(), el,
                                   [](double e, double v) { return e > v; });
  if ((it != edges_.end() && std::abs(*it - el) <= kAngleMarginDeg) ||
      (it != edges_.begin() && std::abs(*(it - 1) - el) <= kAngleMarginDeg))
    sure = false;
  return static_cast<int>(it - edges_.begin());
}

inline int FastProjection::col_of(float az_rad, bool& sure) const {
  double az = static_cast<double>(az_rad) * kDeg;
  if (full_circle_) {
    if (az < g_.az_min_deg) az += 360.0;
    else if (az > g_.az_max_deg) az -= 360.0;
  }
  const double t = (g_.az_max_deg - az) * col_scale_;
  if (t > col_margin_ && t < g_.cols - col_margin_) {
    if (!clear_of_edge(t, col_margin_)) sure = false;
    return static_cast<int>(t);
  }
  // Near the seam (or the field's edges), or NaN (a point on the z axis).
  if (!full_circle_ && (t < -col_margin_ || t > g_.cols + col_margin_)) return kOutOfFov;
  sure = false;
  return 0;
}

int32_t FastProjection::decide(std::size_t i, const PointCloud& cloud, float range, float az,
                               float el, uint64_t& exact) const {
  if (!valid_range(range)) return kInvalid;
  bool sure = true;
  const int u = row_of(i, cloud, el, sure);
  if (u == kInvalid) return kInvalid;
  if (sure && u == kOutOfFov) return kOutOfFov;
  const int v = col_of(az, sure);
  if (sure) return (u < 0 || v < 0) ? kOutOfFov : u * g_.cols + v;
  ++exact;
  auto row_fn = [&](std::size_t k, double e) {
    if (!rings_) return row_of_elevation(e, g_);
    bool unused = true;
    return row_of(k, cloud, 0.0f, unused);
  };
  return exact_pixel(cloud, i, g_, row_fn).code;
}

#ifdef LIDARQ_FAST_PROJECTION_AVX2
namespace {
constexpr int32_t kPending = -3;
}  // namespace

// row_of and col_of for 8 lanes in float (set_vector_bounds): a lane is decided only where
// both are sure with the widened margins, so the scalar rules (and their proof by the
// margin) cover it.
inline __m256i FastProjection::decide8(__m256 range, __m256 az, __m256 el, int& pending) const {
  const VectorBounds& b = vb_;
  const auto set = [](float v) { return _mm256_set1_ps(v); };
  const __m256 valid = _mm256_and_ps(_mm256_cmp_ps(range, set(kMinRange), _CMP_GE_OQ),
                                     _mm256_cmp_ps(range, set(kMaxRange), _CMP_LE_OQ));
  // Rows.
  const __m256 el_out = _mm256_or_ps(_mm256_cmp_ps(el, set(b.el_out_hi), _CMP_GT_OQ),
                                     _mm256_cmp_ps(el, set(b.el_out_lo), _CMP_LT_OQ));
  __m256 row_ok = _mm256_and_ps(_mm256_cmp_ps(el, set(b.el_sure_hi), _CMP_LT_OQ),
                                _mm256_cmp_ps(el, set(b.el_sure_lo), _CMP_GT_OQ));
  __m256i row;
  if (edges_.empty() && g_.row_elevation_deg.empty()) {
    const __m256 s = _mm256_mul_ps(_mm256_sub_ps(set(b.row_base), el), set(b.row_scale));
    const __m256 f = _mm256_sub_ps(s, _mm256_floor_ps(s));
    row_ok = _mm256_and_ps(row_ok, _mm256_and_ps(_mm256_cmp_ps(f, set(b.row_margin), _CMP_GT_OQ),
                                                 _mm256_cmp_ps(f, set(b.row_frac_hi), _CMP_LT_OQ)));
    row = _mm256_min_epi32(_mm256_cvttps_epi32(s), _mm256_set1_epi32(g_.rows - 1));
  } else if (edges_.empty()) {
    row = _mm256_setzero_si256();
  } else {
    __m256i bin = _mm256_cvttps_epi32(
        _mm256_mul_ps(_mm256_sub_ps(el, set(b.bin_low)), set(b.bin_scale)));
    bin = _mm256_max_epi32(_mm256_min_epi32(bin, _mm256_set1_epi32(kElevationBins - 1)),
                           _mm256_setzero_si256());
    row = _mm256_i32gather_epi32(bin_row32_.data(), bin, 4);
    row_ok = _mm256_andnot_ps(_mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_setzero_si256(), row)),
                              row_ok);
  }
  // Columns.
  if (full_circle_) {
    const __m256 lt = _mm256_cmp_ps(az, set(b.az_min), _CMP_LT_OQ);
    const __m256 gt = _mm256_andnot_ps(lt, _mm256_cmp_ps(az, set(b.az_max), _CMP_GT_OQ));
    az = _mm256_blendv_ps(az, _mm256_add_ps(az, set(b.turn)), lt);
    az = _mm256_blendv_ps(az, _mm256_sub_ps(az, set(b.turn)), gt);
  }
  const __m256 t = _mm256_mul_ps(_mm256_sub_ps(set(b.az_max), az), set(b.col_scale));
  const __m256 inside = _mm256_and_ps(_mm256_cmp_ps(t, set(b.col_margin), _CMP_GT_OQ),
                                      _mm256_cmp_ps(t, set(b.col_inside_hi), _CMP_LT_OQ));
  const __m256 f = _mm256_sub_ps(t, _mm256_floor_ps(t));
  const __m256 col_ok = _mm256_and_ps(
      inside, _mm256_and_ps(_mm256_cmp_ps(f, set(b.col_margin), _CMP_GT_OQ),
                            _mm256_cmp_ps(f, set(b.col_frac_hi), _CMP_LT_OQ)));
  __m256 col_out = _mm256_setzero_ps();
  if (!full_circle_)
    col_out = _mm256_or_ps(_mm256_cmp_ps(t, set(-b.col_margin), _CMP_LT_OQ),
                           _mm256_cmp_ps(t, set(b.col_out_hi), _CMP_GT_OQ));
  const __m256i col = _mm256_cvttps_epi32(t);

  // invalid, else surely out of the rows, else row and column both sure.
  const __m256i pixel = _mm256_add_epi32(_mm256_mullo_epi32(row, _mm256_set1_epi32(g_.cols)), col);
  const auto blend = [](__m256i a, __m256i v, __m256 m) {
    return _mm256_blendv_epi8(a, v, _mm256_castps_si256(m));
  };
  __m256i code = _mm256_set1_epi32(kPending);
  code = blend(code, _mm256_set1_epi32(kOutOfFov), _mm256_and_ps(row_ok, col_out));
  code = blend(code, pixel, _mm256_and_ps(row_ok, col_ok));
  code = blend(code, _mm256_set1_epi32(kOutOfFov), el_out);
  code = blend(_mm256_set1_epi32(kInvalid), code, valid);
  pending = _mm256_movemask_ps(
      _mm256_castsi256_ps(_mm256_cmpeq_epi32(code, _mm256_set1_epi32(kPending))));
  return code;
}
#endif

ClassifyCounts FastProjection::classify(const PointCloud& cloud, std::size_t begin,
                                        std::size_t end, int32_t* code, float* range, float* az,
                                        float* el) const {
  ClassifyCounts c;
  const float *x = cloud.x.data(), *y = cloud.y.data(), *z = cloud.z.data();
  std::size_t i = begin;
#ifdef LIDARQ_FAST_PROJECTION_AVX2
  // One pass, 8 points at a time: ranges, angles and, without rings, the pixel; the lanes the
  // vector rules leave undecided go through the scalar ones.
  for (; i + 8 <= end; i += 8) {
    const __m256 vx = _mm256_loadu_ps(x + i), vy = _mm256_loadu_ps(y + i),
                 vz = _mm256_loadu_ps(z + i);
    __m256 a, e;
    angles_avx2(vx, vy, vz, a, e);
    const __m128 r_lo = range_avx2(_mm256_castps256_ps128(vx), _mm256_castps256_ps128(vy),
                                   _mm256_castps256_ps128(vz));
    const __m128 r_hi = range_avx2(_mm256_extractf128_ps(vx, 1), _mm256_extractf128_ps(vy, 1),
                                   _mm256_extractf128_ps(vz, 1));
    _mm_storeu_ps(range + i, r_lo);
    _mm_storeu_ps(range + i + 4, r_hi);
    _mm256_storeu_ps(az + i, a);
    _mm256_storeu_ps(el + i, e);
    if (rings_) {
      for (std::size_t k = i; k < i + 8; ++k) code[k] = decide(k, cloud, range[k], az[k], el[k], c.exact);
      continue;
    }
    int pending = 0;
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(code + i),
                        decide8(_mm256_set_m128(r_hi, r_lo), a, e, pending));
    for (unsigned bits = static_cast<unsigned>(pending); bits; bits &= bits - 1) {
      const std::size_t k = i + static_cast<std::size_t>(__builtin_ctz(bits));
      code[k] = decide(k, cloud, range[k], az[k], el[k], c.exact);
    }
  }
#endif
  for (; i < end; ++i) {
    range[i] = range_scalar(x[i], y[i], z[i]);
    fast_angles(x + i, y + i, z + i, 1, az + i, el + i);
    code[i] = decide(i, cloud, range[i], az[i], el[i], c.exact);
  }
  for (i = begin; i < end; ++i) {
    c.invalid += code[i] == kInvalid;
    c.out_of_fov += code[i] == kOutOfFov;
  }
  c.used = (end - begin) - c.invalid - c.out_of_fov;
  return c;
}

}  // namespace lidarq::detail
