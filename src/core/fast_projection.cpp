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

// The low 32 bits of each 64-bit lane of a double mask, as four 32-bit lanes.
inline __m128i narrow_mask(__m256d m) {
  const __m256i pick = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
  return _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(_mm256_castpd_si256(m), pick));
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
  if (rings_ || g_.row_elevation_deg.empty()) return;
  const auto& t = g_.row_elevation_deg;
  for (std::size_t u = 1; u < t.size(); ++u) edges_.push_back((t[u - 1] + t[u]) / 2);
  // A bin is decided when no edge lies within a bin's width (the slack of computing the bin)
  // plus the angle's error of it.
  bin_low_ = g_.el_min_deg;
  const double width = (g_.el_max_deg - g_.el_min_deg) / kElevationBins;
  bin_scale_ = 1.0 / width;
  bin_row_.resize(kElevationBins);
  bin_row32_.resize(kElevationBins);
  for (int b = 0; b < kElevationBins; ++b) {
    const double lo = bin_low_ + (b - 1) * width - kAngleMarginDeg;
    const double hi = bin_low_ + (b + 2) * width + kAngleMarginDeg;
    // Rows count down from the top: the row of elevation e is the number of edges above it.
    const auto above_hi = std::count_if(edges_.begin(), edges_.end(), [&](double e) { return e > hi; });
    const auto above_lo = std::count_if(edges_.begin(), edges_.end(), [&](double e) { return e > lo; });
    bin_row_[static_cast<std::size_t>(b)] =
        above_hi == above_lo ? static_cast<int16_t>(above_hi) : int16_t{-1};
    bin_row32_[static_cast<std::size_t>(b)] = bin_row_[static_cast<std::size_t>(b)];
  }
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

// row_of and col_of for 4 lanes, each comparison the scalar one: a lane is decided only where
// both would be sure, so the scalar rules (and their proof by the margin) cover it.
inline __m128i FastProjection::decide4(__m128 rangef, __m128 azf, __m128 elf,
                                       int& pending) const {
  const __m256d m = _mm256_set1_pd(kAngleMarginDeg), deg = _mm256_set1_pd(kDeg);
  const __m256d one = _mm256_set1_pd(1.0);
  const __m128i valid = _mm_castps_si128(
      _mm_and_ps(_mm_cmp_ps(rangef, _mm_set1_ps(kMinRange), _CMP_GE_OQ),
                 _mm_cmp_ps(rangef, _mm_set1_ps(kMaxRange), _CMP_LE_OQ)));

  // Rows.
  const __m256d el = _mm256_mul_pd(_mm256_cvtps_pd(elf), deg);
  const __m256d el_max = _mm256_set1_pd(g_.el_max_deg), el_min = _mm256_set1_pd(g_.el_min_deg);
  const __m128i el_out = narrow_mask(
      _mm256_or_pd(_mm256_cmp_pd(el, _mm256_add_pd(el_max, m), _CMP_GT_OQ),
                   _mm256_cmp_pd(el, _mm256_sub_pd(el_min, m), _CMP_LT_OQ)));
  __m256d row_sure = _mm256_and_pd(_mm256_cmp_pd(el, _mm256_sub_pd(el_max, m), _CMP_LT_OQ),
                                   _mm256_cmp_pd(el, _mm256_add_pd(el_min, m), _CMP_GT_OQ));
  __m128i row;
  if (edges_.empty() && g_.row_elevation_deg.empty()) {
    const __m256d s = _mm256_mul_pd(_mm256_sub_pd(el_max, el), _mm256_set1_pd(row_scale_));
    const __m256d f = _mm256_sub_pd(s, _mm256_floor_pd(s));
    const __m256d rm = _mm256_set1_pd(row_margin_);
    row_sure = _mm256_and_pd(row_sure, _mm256_and_pd(_mm256_cmp_pd(f, rm, _CMP_GT_OQ),
                                                     _mm256_cmp_pd(f, _mm256_sub_pd(one, rm),
                                                                   _CMP_LT_OQ)));
    row = _mm_min_epi32(_mm256_cvttpd_epi32(s), _mm_set1_epi32(g_.rows - 1));
  } else if (edges_.empty()) {
    row = _mm_setzero_si128();
  } else {
    __m128i b = _mm256_cvttpd_epi32(_mm256_mul_pd(
        _mm256_sub_pd(el, _mm256_set1_pd(bin_low_)), _mm256_set1_pd(bin_scale_)));
    b = _mm_max_epi32(_mm_min_epi32(b, _mm_set1_epi32(kElevationBins - 1)), _mm_setzero_si128());
    row = _mm_i32gather_epi32(bin_row32_.data(), b, 4);
  }
  __m128i row_ok = narrow_mask(row_sure);
  row_ok = _mm_andnot_si128(_mm_cmplt_epi32(row, _mm_setzero_si128()), row_ok);

  // Columns.
  __m256d az = _mm256_mul_pd(_mm256_cvtps_pd(azf), deg);
  const __m256d az_min = _mm256_set1_pd(g_.az_min_deg), az_max = _mm256_set1_pd(g_.az_max_deg);
  if (full_circle_) {
    const __m256d lt = _mm256_cmp_pd(az, az_min, _CMP_LT_OQ);
    const __m256d gt = _mm256_andnot_pd(lt, _mm256_cmp_pd(az, az_max, _CMP_GT_OQ));
    const __m256d turn = _mm256_set1_pd(360.0);
    az = _mm256_blendv_pd(az, _mm256_add_pd(az, turn), lt);
    az = _mm256_blendv_pd(az, _mm256_sub_pd(az, turn), gt);
  }
  const __m256d t = _mm256_mul_pd(_mm256_sub_pd(az_max, az), _mm256_set1_pd(col_scale_));
  const __m256d cm = _mm256_set1_pd(col_margin_);
  const __m256d inside =
      _mm256_and_pd(_mm256_cmp_pd(t, cm, _CMP_GT_OQ),
                    _mm256_cmp_pd(t, _mm256_sub_pd(_mm256_set1_pd(g_.cols), cm), _CMP_LT_OQ));
  const __m256d f = _mm256_sub_pd(t, _mm256_floor_pd(t));
  const __m128i col_ok = narrow_mask(_mm256_and_pd(
      inside, _mm256_and_pd(_mm256_cmp_pd(f, cm, _CMP_GT_OQ),
                            _mm256_cmp_pd(f, _mm256_sub_pd(one, cm), _CMP_LT_OQ))));
  __m128i col_out = _mm_setzero_si128();
  if (!full_circle_)
    col_out = narrow_mask(_mm256_or_pd(
        _mm256_cmp_pd(t, _mm256_sub_pd(_mm256_setzero_pd(), cm), _CMP_LT_OQ),
        _mm256_cmp_pd(t, _mm256_add_pd(_mm256_set1_pd(g_.cols), cm), _CMP_GT_OQ)));
  const __m128i col = _mm256_cvttpd_epi32(t);

  // invalid, else surely out of the rows, else row and column both sure.
  const __m128i pixel = _mm_add_epi32(_mm_mullo_epi32(row, _mm_set1_epi32(g_.cols)), col);
  __m128i code = _mm_set1_epi32(kPending);
  code = _mm_blendv_epi8(code, _mm_set1_epi32(kOutOfFov), _mm_and_si128(row_ok, col_out));
  code = _mm_blendv_epi8(code, pixel, _mm_and_si128(row_ok, col_ok));
  code = _mm_blendv_epi8(code, _mm_set1_epi32(kOutOfFov), el_out);
  code = _mm_blendv_epi8(_mm_set1_epi32(kInvalid), code, valid);
  pending = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(code, _mm_set1_epi32(kPending))));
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
    int pending_lo = 0, pending_hi = 0;
    _mm_storeu_si128(reinterpret_cast<__m128i*>(code + i),
                     decide4(r_lo, _mm256_castps256_ps128(a), _mm256_castps256_ps128(e),
                             pending_lo));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(code + i + 4),
                     decide4(r_hi, _mm256_extractf128_ps(a, 1), _mm256_extractf128_ps(e, 1),
                             pending_hi));
    for (unsigned bits = static_cast<unsigned>(pending_lo | pending_hi << 4); bits;
         bits &= bits - 1) {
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
