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

constexpr int kElevationBins = 8192;

}  // namespace

void fast_angles(const float* x, const float* y, const float* z, std::size_t n, float* az,
                 float* el) {
  std::size_t i = 0;
#ifdef LIDARQ_FAST_PROJECTION_AVX2
  for (; i + 8 <= n; i += 8) {
    const __m256 vx = _mm256_loadu_ps(x + i), vy = _mm256_loadu_ps(y + i),
                 vz = _mm256_loadu_ps(z + i);
    _mm256_storeu_ps(az + i, atan2_avx2(vy, vx));
    const __m256 h = _mm256_sqrt_ps(_mm256_fmadd_ps(vx, vx, _mm256_mul_ps(vy, vy)));
    _mm256_storeu_ps(el + i, atan2_avx2(vz, h));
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
  for (int b = 0; b < kElevationBins; ++b) {
    const double lo = bin_low_ + (b - 1) * width - kAngleMarginDeg;
    const double hi = bin_low_ + (b + 2) * width + kAngleMarginDeg;
    // Rows count down from the top: the row of elevation e is the number of edges above it.
    const auto above_hi = std::count_if(edges_.begin(), edges_.end(), [&](double e) { return e > hi; });
    const auto above_lo = std::count_if(edges_.begin(), edges_.end(), [&](double e) { return e > lo; });
    bin_row_[static_cast<std::size_t>(b)] =
        above_hi == above_lo ? static_cast<int16_t>(above_hi) : int16_t{-1};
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

ClassifyCounts FastProjection::classify(const PointCloud& cloud, std::size_t begin,
                                        std::size_t end, int32_t* code, float* range, float* az,
                                        float* el) const {
  ClassifyCounts c;
  const float *x = cloud.x.data(), *y = cloud.y.data(), *z = cloud.z.data();
  std::size_t i = begin;
#ifdef LIDARQ_FAST_PROJECTION_AVX2
  for (; i + 4 <= end; i += 4)
    _mm_storeu_ps(range + i, range_avx2(_mm_loadu_ps(x + i), _mm_loadu_ps(y + i),
                                        _mm_loadu_ps(z + i)));
#endif
  for (; i < end; ++i) range[i] = range_scalar(x[i], y[i], z[i]);
  fast_angles(x + begin, y + begin, z + begin, end - begin, az + begin, el + begin);

  auto row_fn = [&](std::size_t k, double e) {
    if (!rings_) return row_of_elevation(e, g_);
    bool unused = true;
    return row_of(k, cloud, 0.0f, unused);
  };
  for (i = begin; i < end; ++i) {
    if (!valid_range(range[i])) {
      code[i] = kInvalid;
      ++c.invalid;
      continue;
    }
    bool sure = true;
    const int u = row_of(i, cloud, el[i], sure);
    int32_t out;
    if (u == kInvalid) {
      out = kInvalid;
    } else if (sure && u == kOutOfFov) {
      out = kOutOfFov;
    } else {
      const int v = col_of(az[i], sure);
      if (!sure) {
        ++c.exact;
        out = exact_pixel(cloud, i, g_, row_fn).code;
      } else {
        out = (u < 0 || v < 0) ? kOutOfFov : u * g_.cols + v;
      }
    }
    code[i] = out;
    if (out == kInvalid) ++c.invalid;
    else if (out == kOutOfFov) ++c.out_of_fov;
    else ++c.used;
  }
  return c;
}

}  // namespace lidarq::detail
