#include "cpu/cell_sums.hpp"

#include <algorithm>
#include <cstring>
#include <limits>

#include "lidarq/range_image.hpp"

namespace lidarq::cpu {

namespace {

// Eight floats and four doubles to a register with AVX (two SSE registers without), as GCC and
// Clang vector extensions: the loops below keep double sums, which compilers do not vectorise
// on their own since that reorders the additions.
using F4 = float __attribute__((vector_size(16)));
using F8 = float __attribute__((vector_size(32)));
using D4 = double __attribute__((vector_size(32)));
constexpr int kLanes = 8;

F8 load(const float* p) {
  F8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
void store(float* p, F8 v) { std::memcpy(p, &v, sizeof v); }
D4 low(F8 v) { return __builtin_convertvector(__builtin_shufflevector(v, v, 0, 1, 2, 3), D4); }
D4 high(F8 v) { return __builtin_convertvector(__builtin_shufflevector(v, v, 4, 5, 6, 7), D4); }
F8 join(D4 a, D4 b) {
  return __builtin_shufflevector(__builtin_convertvector(a, F4), __builtin_convertvector(b, F4), 0, 1,
                                 2, 3, 4, 5, 6, 7);
}
double sum(D4 v) { return (v[0] + v[1]) + (v[2] + v[3]); }
F8 splat(float x) { return F8{} + x; }

// valid_range and valid_intensity lane by lane (false for NaN, as theirs).
auto valid_ranges(F8 x) { return (x >= splat(kMinRange)) & (x <= splat(kMaxRange)); }
auto valid_intensities(F8 y) {
  return (y >= splat(-kMaxIntensity)) & (y <= splat(kMaxIntensity));
}

}  // namespace

CellStats cell_stats(const CellView& c) {
  const F8 zero{}, one = splat(1.0f), inf = splat(std::numeric_limits<float>::infinity());
  F8 count{}, corrupt{}, lo = inf, hi = -inf;
  D4 range_sum[2] = {}, intensity_sum[2] = {};
  double range_tail = 0.0, intensity_tail = 0.0;
  int n_tail = 0, corrupt_tail = 0;
  float lo_tail = inf[0], hi_tail = -inf[0];
  for (int du = 0; du < c.rows; ++du) {
    const float* r = c.range + static_cast<std::ptrdiff_t>(du) * c.stride;
    const float* g = c.intensity + static_cast<std::ptrdiff_t>(du) * c.stride;
    int dv = 0;
    for (; dv + kLanes <= c.cols; dv += kLanes) {
      const F8 x = load(r + dv), y = load(g + dv);
      const auto valid = valid_ranges(x);
      const auto good = valid_intensities(y);
      const F8 xv = valid ? x : zero, yv = (valid & good) ? y : zero;
      count += valid ? one : zero;
      corrupt += (valid & ~good) ? one : zero;
      const F8 x_lo = valid ? x : inf, x_hi = valid ? x : -inf;
      lo = x_lo < lo ? x_lo : lo;
      hi = x_hi > hi ? x_hi : hi;
      range_sum[0] += low(xv);
      range_sum[1] += high(xv);
      intensity_sum[0] += low(yv);
      intensity_sum[1] += high(yv);
    }
    for (; dv < c.cols; ++dv) {
      if (!valid_range(r[dv])) continue;
      ++n_tail;
      range_tail += r[dv];
      if (valid_intensity(g[dv]))
        intensity_tail += g[dv];
      else
        ++corrupt_tail;
      lo_tail = std::min(lo_tail, r[dv]);
      hi_tail = std::max(hi_tail, r[dv]);
    }
  }
  CellStats s;
  s.n = n_tail;
  for (int k = 0; k < kLanes; ++k) {
    s.n += static_cast<int>(count[k]);  // exact: a lane counts far fewer than 2^24 pixels
    corrupt_tail += static_cast<int>(corrupt[k]);
    lo_tail = std::min(lo_tail, lo[k]);
    hi_tail = std::max(hi_tail, hi[k]);
  }
  if (s.n > 0) {
    s.mean_range = (sum(range_sum[0]) + sum(range_sum[1]) + range_tail) / s.n;
    s.mean_intensity = corrupt_tail > 0
                           ? std::numeric_limits<double>::quiet_NaN()
                           : (sum(intensity_sum[0]) + sum(intensity_sum[1]) + intensity_tail) / s.n;
    s.all_equal = lo_tail == hi_tail;
  }
  return s;
}

double centred_column(const CellView& c, double mean, float* z) {
  // Centred in double: ranges of a cell share most leading digits, which centring in float
  // would lose.
  const F8 zero{}, one = splat(1.0f);
  const D4 m = D4{} + mean;
  D4 den[2] = {};
  double tail = 0.0;
  for (int du = 0; du < c.rows; ++du) {
    const float* r = c.range + static_cast<std::ptrdiff_t>(du) * c.stride;
    float* out = z + static_cast<std::ptrdiff_t>(du) * c.cols;
    int dv = 0;
    for (; dv + kLanes <= c.cols; dv += kLanes) {
      const F8 x = load(r + dv);
      const auto valid = valid_ranges(x);
      const F8 xv = valid ? x : zero, keep = valid ? one : zero;
      const D4 d0 = (low(xv) - m) * low(keep), d1 = (high(xv) - m) * high(keep);
      den[0] += d0 * d0;
      den[1] += d1 * d1;
      store(out + dv, join(d0, d1));
    }
    for (; dv < c.cols; ++dv) {
      const double d = valid_range(r[dv]) ? r[dv] - mean : 0.0;
      out[dv] = static_cast<float>(d);
      tail += d * d;
    }
  }
  return sum(den[0]) + sum(den[1]) + tail;
}

double centred_sum_squares(const CellView& c, double mean) {
  double den = 0.0;
  for (int du = 0; du < c.rows; ++du)
    for (int dv = 0; dv < c.cols; ++dv) {
      const float r = c.range_at(du, dv);
      const double d = valid_range(r) ? r - mean : 0.0;
      den += d * d;
    }
  return den;
}

void mask_column(const CellView& c, float* m) {
  for (int du = 0; du < c.rows; ++du) {
    const float* r = c.range + static_cast<std::ptrdiff_t>(du) * c.stride;
    for (int dv = 0; dv < c.cols; ++dv) m[du * c.cols + dv] = valid_range(r[dv]) ? 1.0f : 0.0f;
  }
}

double valid_pixels(const CellView& c, double mean, PixelList& out) {
  out.clear();
  double den = 0.0;
  for (int du = 0; du < c.rows; ++du)
    for (int dv = 0; dv < c.cols; ++dv) {
      const float r = c.range_at(du, dv);
      if (!valid_range(r)) continue;
      out.index.push_back(du * c.cols + dv);
      out.z.push_back(r - mean);
      den += out.z.back() * out.z.back();
    }
  return den;
}

void invalid_pixels(const CellView& c, PixelList& out) {
  out.clear();
  for (int du = 0; du < c.rows; ++du)
    for (int dv = 0; dv < c.cols; ++dv)
      if (!valid_range(c.range_at(du, dv))) out.index.push_back(du * c.cols + dv);
}

PairSums direct_pairs(const BandWeights& w, const PixelList& v) {
  double numerator = 0.0, weight_sum = 0.0;
  const int n = v.size();
  for (int i = 0; i < n; ++i) {
    double row_num = 0.0, row_w = 0.0;
    for (int j = i + 1; j < n; ++j) {
      const double wij = w.at(v.index[i], v.index[j]);
      row_num += wij * v.z[j];
      row_w += wij;
    }
    numerator += row_num * v.z[i];
    weight_sum += row_w;
  }
  // Each unordered pair stands for (i, j) and (j, i).
  return {2.0 * numerator, 2.0 * weight_sum};
}

double weight_sum_without(const BandWeights& w, const PixelList& inv) {
  const int k = inv.size();
  double touching = 0.0, among = 0.0;
  for (int i = 0; i < k; ++i) {
    touching += w.row_sum[static_cast<std::size_t>(inv.index[i])];
    for (int j = i + 1; j < k; ++j) among += w.at(inv.index[i], inv.index[j]);
  }
  // Pairs with one end invalid were subtracted once per end; pairs with both ends twice, so
  // they are added back (2 * among counts both orders).
  return w.total - 2.0 * touching + 2.0 * among;
}

double dot_double(const float* x, const float* y, int p) {
  // Eight independent sums: one would serialise on the latency of double adds.
  double s[8] = {};
  int i = 0;
  for (; i + 8 <= p; i += 8)
    for (int k = 0; k < 8; ++k) s[k] += static_cast<double>(x[i + k]) * y[i + k];
  for (; i < p; ++i) s[0] += static_cast<double>(x[i]) * y[i];
  return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]));
}

}  // namespace lidarq::cpu
