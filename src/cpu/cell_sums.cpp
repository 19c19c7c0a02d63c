#include "cpu/cell_sums.hpp"

#include <algorithm>
#include <limits>

namespace lidarq::cpu {

CellStats cell_stats(const CellView& c) {
  CellStats s;
  double range_sum = 0.0, intensity_sum = 0.0;
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (int du = 0; du < c.rows; ++du) {
    const float* r = c.range + static_cast<std::ptrdiff_t>(du) * c.stride;
    const float* g = c.intensity + static_cast<std::ptrdiff_t>(du) * c.stride;
    for (int dv = 0; dv < c.cols; ++dv) {
      if (!(r[dv] > 0.0f)) continue;
      ++s.n;
      range_sum += r[dv];
      intensity_sum += g[dv];
      lo = std::min(lo, r[dv]);
      hi = std::max(hi, r[dv]);
    }
  }
  if (s.n > 0) {
    s.mean_range = range_sum / s.n;
    s.mean_intensity = intensity_sum / s.n;
    s.all_equal = lo == hi;
  }
  return s;
}

double centred_column(const CellView& c, double mean, float* z) {
  double den = 0.0;
  for (int du = 0; du < c.rows; ++du) {
    const float* r = c.range + static_cast<std::ptrdiff_t>(du) * c.stride;
    float* out = z + static_cast<std::ptrdiff_t>(du) * c.cols;
    for (int dv = 0; dv < c.cols; ++dv) {
      // Centred in double: ranges of a cell share most leading digits, so centring in float
      // would lose them.
      const double d = r[dv] > 0.0f ? r[dv] - mean : 0.0;
      out[dv] = static_cast<float>(d);
      den += d * d;
    }
  }
  return den;
}

double centred_sum_squares(const CellView& c, double mean) {
  double den = 0.0;
  for (int du = 0; du < c.rows; ++du)
    for (int dv = 0; dv < c.cols; ++dv) {
      const float r = c.range_at(du, dv);
      const double d = r > 0.0f ? r - mean : 0.0;
      den += d * d;
    }
  return den;
}

void mask_column(const CellView& c, float* m) {
  for (int du = 0; du < c.rows; ++du) {
    const float* r = c.range + static_cast<std::ptrdiff_t>(du) * c.stride;
    for (int dv = 0; dv < c.cols; ++dv) m[du * c.cols + dv] = r[dv] > 0.0f ? 1.0f : 0.0f;
  }
}

double valid_pixels(const CellView& c, double mean, PixelList& out) {
  out.clear();
  double den = 0.0;
  for (int du = 0; du < c.rows; ++du)
    for (int dv = 0; dv < c.cols; ++dv) {
      const float r = c.range_at(du, dv);
      if (!(r > 0.0f)) continue;
      out.du.push_back(du);
      out.dv.push_back(dv);
      out.z.push_back(r - mean);
      den += out.z.back() * out.z.back();
    }
  return den;
}

void invalid_pixels(const CellView& c, PixelList& out) {
  out.clear();
  for (int du = 0; du < c.rows; ++du)
    for (int dv = 0; dv < c.cols; ++dv)
      if (!(c.range_at(du, dv) > 0.0f)) {
        out.du.push_back(du);
        out.dv.push_back(dv);
      }
}

PairSums direct_pairs(const BandWeights& w, const PixelList& v) {
  double numerator = 0.0, weight_sum = 0.0;
  const int n = v.size();
  for (int i = 0; i < n; ++i) {
    double row_num = 0.0, row_w = 0.0;
    for (int j = i + 1; j < n; ++j) {
      const double wij = w.weight(v.du[i], v.dv[i], v.du[j], v.dv[j]);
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
    touching += w.row_sum[static_cast<std::size_t>(inv.du[i] * w.cell_cols + inv.dv[i])];
    for (int j = i + 1; j < k; ++j) among += w.weight(inv.du[i], inv.dv[i], inv.du[j], inv.dv[j]);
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
