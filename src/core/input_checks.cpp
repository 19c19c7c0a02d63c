// The input checks of input_checks.hpp. Thresholds (docs/METRIC.md section 9) were set on the
// real frames of ../shared/data, where none fires, against the wrong inputs of issue 13, where
// each does by a wide margin:
//   row_elevation_step: clean KITTI, nuScenes, WADS, RADIATE <= 0.02; hdl32 on an HDL-64E
//     frame 0.36, hdl64 on WADS 0.52. Warn above 0.1.
//   returns_per_beam: KITTI 2022, nuScenes 1081, WADS 1800, RADIATE 2120 against their presets'
//     2048, 1024, 1792, 1024 columns; 4096 columns are 2x KITTI's. Warn above 1.25x.
//   origin_offset_m (rings only): nuScenes -0.05, RADIATE 0.00; the same frames moved 0.19 m
//     give 0.14 and 0.19. Warn beyond 0.1 m.

#include "lidarq/input_checks.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>
#include <optional>

#include <fmt/format.h>

#include "core/beam_rows.hpp"
#include "core/fast_projection.hpp"
#include "core/rows_cloud.hpp"

namespace lidarq {

namespace {

constexpr double kOutOfFovShare = 0.10;
constexpr double kRowStepLimit = 0.1;     // beam spacings
constexpr double kFinerGridRatio = 1.25;  // columns / returns per beam
constexpr double kEmptyRowShare = 0.5;    // of the rows between the lowest and highest beam
constexpr double kOffsetLimitM = 0.1;
constexpr std::size_t kMinPointsPerRow = 50;
constexpr std::size_t kMaxRows = 16;  // rows measured for the row statistics
constexpr int kMinRows = 8;
constexpr double kMinRangeForOffset = 1.5;  // m: nearer points are the vehicle's own
constexpr double kDeg = 180.0 / std::numbers::pi;

template <class T>
double median(std::vector<T>& v) {
  if (v.empty()) return 0;
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// The spacing of row u's beam from its nearest neighbour.
double row_spacing(int u, const ImageGeometry& g) {
  const auto& t = g.row_elevation_deg;
  if (t.size() < 2) return g.delta_el();
  double s = 1e9;
  if (u > 0) s = std::min(s, t[u - 1] - t[u]);
  if (u + 1 < static_cast<int>(t.size())) s = std::min(s, t[u] - t[u + 1]);
  return s;
}

// The vertical offset of the points' origin from each ring's fit el = a + dz cos(a) / range.
template <class Cloud>
void measure_offset(const Cloud& c, BeamStats& out) {
  int rings = 0;
  for (std::size_t i = 0; i < c.size(); ++i) rings = std::max(rings, static_cast<int>(c.ring[i]) + 1);
  struct Sums { double n = 0, x = 0, y = 0, xx = 0, xy = 0; };
  // Scratch kept per thread, so a steady stream of frames allocates nothing here.
  thread_local std::vector<Sums> s;
  s.assign(static_cast<std::size_t>(rings), Sums{});
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double h = std::sqrt(double(c.x[i]) * c.x[i] + double(c.y[i]) * c.y[i]);
    const double range = std::sqrt(h * h + double(c.z[i]) * c.z[i]);
    if (!std::isfinite(range) || range < kMinRangeForOffset) continue;
    Sums& r = s[static_cast<std::size_t>(c.ring[i])];
    const double x = 1.0 / range, y = std::atan2(c.z[i], h);
    r.n += 1; r.x += x; r.y += y; r.xx += x * x; r.xy += x * y;
  }
  thread_local std::vector<double> dz;
  dz.clear();
  for (const Sums& r : s) {
    if (r.n < kMinPointsPerRow) continue;
    const double var = r.xx - r.x * r.x / r.n;
    if (var <= 0) continue;
    const double b = (r.xy - r.x * r.y / r.n) / var;
    const double a = (r.y - b * r.x) / r.n;
    dz.push_back(b / std::cos(a));
  }
  out.rings_measured = static_cast<int>(dz.size());
  out.origin_offset_m = median(dz);
}

std::string percent(double share) { return fmt::format("{:.1f} %", 100.0 * share); }

// Values that no float32 frame holds: what the low words of float64 values look like. Not
// finite, |v| beyond 1e5, or nonzero below 1e-12, decided on the bits (the magnitude's bits
// order as it does, NaN and infinity above every finite value) without a branch: in branches
// the mix of plausible and not in a float64 file was most of the checks' layout pass.
inline unsigned implausible(float v) {
  constexpr uint32_t kLarge = std::bit_cast<uint32_t>(1e5f), kSmall = std::bit_cast<uint32_t>(1e-12f);
  const uint32_t a = std::bit_cast<uint32_t>(v) & 0x7fffffffu;
  return static_cast<unsigned>(a > kLarge) | static_cast<unsigned>(a - 1u < kSmall - 1u);
}

// The layout tests are shares: about 20,000 points of a frame tell them as well as all. They
// are taken as 40 runs of 500 neighbours spread over the frame (every k-th point touched
// every cache line of the cloud), and fn(i) sees each.
template <class Fn>
void for_sampled(std::size_t n, Fn&& fn) {
  constexpr std::size_t kRuns = 40, kRun = 500;
  if (n <= kRuns * kRun) {
    for (std::size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  for (std::size_t r = 0; r < kRuns; ++r) {
    const std::size_t begin = r * (n / kRuns);
    for (std::size_t i = begin; i < begin + kRun; ++i) fn(i);
  }
}

bool small_integer(float v) { return v >= 0 && v <= 255 && v == std::floor(v); }

// 5-float records (nuScenes) read as 4: every 5th float of the stream is a ring (a small
// integer) while the 4th of each read point is not (x, y, z, intensity and ring in turn).
template <class Cloud>
bool looks_like_five_floats(const Cloud& c) {
  const std::size_t n = c.size();
  if (c.has_ring() || n < 100) return false;
  auto value = [&](std::size_t k) {  // float k of the file
    const std::size_t i = k / 4;
    switch (k % 4) {
      case 0: return c.x[i];
      case 1: return c.y[i];
      case 2: return c.z[i];
      default: return c.intensity[i];
    }
  };
  std::size_t rings = 0, records = 0, integral_intensity = 0, points = 0;
  // Record r of 5 floats ends with float 5 r + 4 of the file.
  for_sampled(4 * n / 5, [&](std::size_t r) {
    rings += small_integer(value(5 * r + 4));
    ++records;
  });
  for_sampled(n, [&](std::size_t i) {
    integral_intensity += small_integer(c.intensity[i]);
    ++points;
  });
  return rings >= 0.99 * static_cast<double>(records) &&
         integral_intensity < 0.9 * static_cast<double>(points);
}

template <class Cloud>
void check_layout(const Cloud& c, std::vector<FrameWarning>& out) {
  std::size_t bad = 0, seen = 0;
  for_sampled(c.size(), [&](std::size_t i) {
    bad += implausible(c.x[i]) + implausible(c.y[i]) + implausible(c.z[i]) +
           implausible(c.intensity[i]);
    ++seen;
  });
  const double share = seen ? static_cast<double>(bad) / (4.0 * static_cast<double>(seen)) : 0;
  if (share > 0.05)
    out.push_back({"bin_layout",
                   fmt::format("{} of the values are NaN, beyond 1e5 or nonzero below 1e-12: the "
                               "file looks like float64 (or another layout) read as float32",
                               percent(share))});
  else if (looks_like_five_floats(c))
    out.push_back({"bin_layout",
                   "every 5th value is a small integer: the file looks like 5 floats a point "
                   "(x y z intensity ring, nuScenes) read as 4; use --fields xyzir"});
}

// The one intensity every point has, if they all have the same.
template <class Cloud>
std::optional<float> constant_intensity(const Cloud& c) {
  if (c.size() == 0) return std::nullopt;
  const float first = c.intensity[0];
  for (std::size_t i = 1; i < c.size(); ++i)
    if (c.intensity[i] != first) return std::nullopt;
  return first;
}

template <class Cloud>
void check_intensity_values(const Cloud& c, std::vector<FrameWarning>& out) {
  if (!c.has_intensity_field) {
    out.push_back({"no_intensity",
                   "the file has no intensity field (read as 0); name one with --intensity-field"});
    return;
  }
  if (auto value = constant_intensity(c))
    out.push_back({"constant_intensity",
                   fmt::format("every point's intensity is {}: the intensity term cannot tell "
                               "cells apart (wrong --intensity-field?)",
                               *value)});
}

// Four histograms of rows, point i counted in the (i % 4)th: neighbouring points share a row,
// and one counter incremented point after point would wait on its own last store each time.
// zeroed() gives them cleared for `rows` rows (kept per thread: no allocation once warm);
// sum_into() adds them up into `count`.
class FourHistograms {
 public:
  std::size_t* zeroed(std::size_t rows) {
    rows_ = rows;
    counts_.assign(4 * rows, 0);
    return counts_.data();
  }
  void sum_into(std::vector<std::size_t>& count) const {
    const std::size_t* c = counts_.data();
    for (std::size_t u = 0; u < rows_; ++u)
      count[u] = c[u] + c[rows_ + u] + c[2 * rows_ + u] + c[3 * rows_ + u];
  }

 private:
  std::size_t rows_ = 0;
  std::vector<std::size_t> counts_;
};

// Every point's azimuth and elevation in degrees, by the projection's fast angles (within
// 1e-4 degrees of atan2: statistics of beam spacings of tenths of a degree do not notice, and
// they cost a fraction of two libm atan2 a point), and its row (-1: none: off the field of view,
// on the axis, not finite), counted per row into `count` (rows entries). In blocks: the points
// are read once, for clouds stored as arrays or not.
template <class Cloud>
void angles_and_rows(const Cloud& c, const detail::RowLookup& lookup, std::vector<float>& az,
                     std::vector<float>& el, std::vector<int>& row, std::vector<std::size_t>& count) {
  constexpr std::size_t kBlock = 256;
  const std::size_t n = c.size();
  az.resize(n);
  el.resize(n);
  row.resize(n);
  const std::size_t rows = count.size();
  thread_local FourHistograms histograms;
  std::size_t* const counts = histograms.zeroed(rows);  // plain pointers: no TLS lookup per point
  float* const az_out = az.data();
  float* const el_out = el.data();
  int* const row_out = row.data();
  const float deg = static_cast<float>(kDeg);
  float x[kBlock], y[kBlock], z[kBlock], a[kBlock], e[kBlock];
  for (std::size_t i0 = 0; i0 < n; i0 += kBlock) {
    const std::size_t m = std::min(kBlock, n - i0);
    for (std::size_t k = 0; k < m; ++k) {
      x[k] = c.x[i0 + k];
      y[k] = c.y[i0 + k];
      z[k] = c.z[i0 + k];
    }
    detail::fast_angles(x, y, z, m, a, e);
    for (std::size_t k = 0; k < m; ++k) {
      const float azk = a[k] * deg, elk = e[k] * deg;
      az_out[i0 + k] = azk;
      el_out[i0 + k] = elk;
      const bool off_axis = x[k] * x[k] + y[k] * y[k] > 0;
      const int r = std::isfinite(elk) && std::isfinite(azk) && off_axis ? lookup.row(elk) : -1;
      row_out[i0 + k] = r;
      if (r >= 0) ++counts[(k & 3) * rows + static_cast<std::size_t>(r)];
    }
  }
  histograms.sum_into(count);
}

// floor(p / d) for every p below 2^31 by a multiplication and a shift (d >= 1), where a
// double product and a conversion each way made a long chain per point. With
// k = 31 + ceil(log2 d) and m = floor(2^k / d) + 1, p m / 2^k exceeds p / d by at most
// p / 2^k < 2^-ceil(log2 d) <= 1 / d, so stays below the next integer; p m < 2^63. d = 0 (no
// valid geometry has it) gives 0 rather than a division by zero.
class ExactQuotient {
 public:
  explicit ExactQuotient(uint32_t d) {
    if (d == 0) return;
    int bits = 0;
    while ((uint64_t{1} << bits) < d) ++bits;
    shift_ = 31 + bits;
    m_ = (uint64_t{1} << shift_) / d + 1;
  }
  uint32_t operator()(uint32_t p) const { return static_cast<uint32_t>((p * m_) >> shift_); }

 private:
  uint64_t m_ = 0;
  int shift_ = 0;
};

// angles_and_rows from where the projection put the points (rows from elevation): a point's
// row is its pixel's, so only points the image holds count, and a point within the fast
// angle's error of a row edge gets the definition's row (the lookup might give its
// neighbour). No angle is computed: the landing's are the ones angles_and_rows computes.
void rows_of_landing(const PointLanding& landing, std::vector<int>& row,
                     std::vector<std::size_t>& count) {
  const std::size_t n = landing.code.size();
  row.resize(n);
  const std::size_t rows = count.size();
  thread_local FourHistograms histograms;
  std::size_t* const counts = histograms.zeroed(rows);
  const int32_t* const code = landing.code.data();
  int* const row_out = row.data();
  const ExactQuotient by_cols(static_cast<uint32_t>(landing.cols));
  for (std::size_t i = 0; i < n; ++i) {
    const int32_t p = code[i];
    const int r = p >= 0 ? static_cast<int>(by_cols(static_cast<uint32_t>(p))) : -1;
    row_out[i] = r;
    if (r >= 0) ++counts[(i & 3) * rows + static_cast<std::size_t>(r)];
  }
  histograms.sum_into(count);
}

// The measured rows of the last landed frame on this thread, and room for each row's points:
// a stream's frames almost always measure the same rows, so the pass that counts the rows
// can also gather those rows' points (count_and_gather), where otherwise a second and a third
// pass over every point find them once the counts are known. A wrong guess costs that pass
// again (inputs of two field-of-views alternating on one thread would pay it every frame).
struct MeasuredRowGuess {
  std::vector<int> rows;          // row of each measured slot, in order
  std::vector<std::size_t> room;  // points each slot can take
  std::size_t grid_rows = 0;      // the grid they were measured on
  uint64_t taken = 0;             // frames the guess was right for (tests)
};

thread_local MeasuredRowGuess row_guess;

// Rows of the landing's points counted into `count` (rows_of_landing's counts, without its
// per-point rows), and the points of the guessed rows placed, as (azimuth, elevation) in
// degrees and in input order, from start[k] on (next[k]: one past the last). False when a row
// held more points than its room: then nothing placed is used.
bool count_and_gather(const PointLanding& landing, const MeasuredRowGuess& guess,
                      std::vector<int>& slot, std::vector<std::size_t>& start,
                      std::vector<std::size_t>& next, std::vector<std::pair<float, float>>& sorted,
                      std::vector<std::size_t>& count) {
  const std::size_t n = landing.code.size();
  const std::size_t rows = count.size();
  const std::size_t slots = guess.rows.size();
  slot.assign(rows + 1, -1);
  start.assign(slots + 1, 0);
  for (std::size_t k = 0; k < slots; ++k) {
    slot[static_cast<std::size_t>(guess.rows[k]) + 1] = static_cast<int>(k);
    start[k + 1] = start[k] + guess.room[k];
  }
  sorted.resize(start.back());
  next.assign(start.begin(), start.end() - 1);
  thread_local FourHistograms histograms;
  std::size_t* const counts = histograms.zeroed(rows);
  const int32_t* const code = landing.code.data();
  const float* const az = landing.azimuth_rad.data();
  const float* const el = landing.elevation_rad.data();
  const int* const slot_of = slot.data();
  std::size_t* const at = next.data();
  std::pair<float, float>* const out = sorted.data();
  const float to_deg = static_cast<float>(kDeg);
  const ExactQuotient by_cols(static_cast<uint32_t>(landing.cols));
  // The current slot's next place and its end in registers while neighbouring points share it.
  int current = -1;
  std::size_t place = 0, end = 0;
  bool fits = true;
  for (std::size_t i = 0; i < n; ++i) {
    const int32_t p = code[i];
    const int r = p >= 0 ? static_cast<int>(by_cols(static_cast<uint32_t>(p))) : -1;
    if (r >= 0) ++counts[(i & 3) * rows + static_cast<std::size_t>(r)];
    const int k = slot_of[r + 1];
    if (k < 0) continue;
    if (k != current) {
      if (current >= 0) at[current] = place;
      current = k;
      place = at[k];
      end = start[static_cast<std::size_t>(k) + 1];
    }
    if (place == end) {
      fits = false;
      continue;
    }
    const float a = az[i] * to_deg, e = el[i] * to_deg;
    out[place] = {a, e};
    place += std::isfinite(a) && std::isfinite(e);  // as measure_beams_of keeps them
  }
  if (current >= 0) at[current] = place;
  histograms.sum_into(count);
  return fits;
}

// The points of the measured rows (row of slot k: measured_row[k]; `rows`: each point's row,
// or -1) as (azimuth, elevation) in degrees, grouped by slot in input order: slot k's from
// start[k] to next[k]. With `finite_only` (a landing's angles), a point without a finite fast
// angle is left out.
void place_measured_rows(const int* rows, std::size_t n, const float* az, const float* els,
                         float to_deg, bool finite_only, const std::vector<int>& measured_row,
                         const std::vector<std::size_t>& count, std::vector<int>& slot,
                         std::vector<std::size_t>& start, std::vector<std::size_t>& next,
                         std::vector<uint32_t>& picked, std::vector<std::pair<float, float>>& sorted) {
  const std::size_t measured = measured_row.size();
  // row + 1 -> measured row, or -1 (row -1, no row, included).
  slot.assign(count.size() + 1, -1);
  start.assign(measured + 1, 0);
  for (std::size_t k = 0; k < measured; ++k) {
    const int u = measured_row[k];
    slot[static_cast<std::size_t>(u) + 1] = static_cast<int>(k);
    start[k + 1] = start[k] + count[static_cast<std::size_t>(u)];
  }
  sorted.resize(start.back());
  next.assign(start.begin(), start.end() - 1);
  const int* const slots = slot.data();
  // First the points of the measured rows, in order, without a branch on the data (which
  // points belong to the measured rows is a coin toss the branch predictor loses) and with
  // one counter in a register (counters in memory, one a row, made each point wait on the
  // last one's store).
  picked.resize(n);
  uint32_t* const pick = picked.data();
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    pick[m] = static_cast<uint32_t>(i);
    m += slots[rows[i] + 1] >= 0;
  }
  // Then each into its row. Neighbouring points mostly share a row, so the row's next place
  // is kept at hand while they do.
  std::size_t* const at = next.data();
  std::pair<float, float>* const out = sorted.data();
  int current = -1;
  std::size_t place = 0;
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t i = pick[j];
    const int k = slots[rows[i] + 1];
    if (k != current) {
      if (current >= 0) at[current] = place;
      current = k;
      place = at[k];
    }
    const float a = az[i] * to_deg, e = els[i] * to_deg;
    // A landed point on the z axis has a pixel (the definition's azimuth 0) but no fast
    // azimuth; angles_and_rows never gives those a row. Such a point is written where the
    // row's next point goes (there is room: it was counted) and not kept.
    out[place] = {a, e};
    place += !finite_only || (std::isfinite(a) && std::isfinite(e));
  }
  if (current >= 0) at[current] = place;
}

template <class Cloud>
BeamStats measure_beams_of(const Cloud& c, const ImageGeometry& g, const PointLanding* landing) {
  BeamStats out;
  // Every point's row, counted; then, for at most kMaxRows rows spread over those with
  // enough points, their points as (azimuth, elevation) grouped by row (a counting sort).
  // Float math and a subset of rows keep this a fraction of a millisecond a frame.
  // Scratch kept per thread, so a steady stream of frames allocates nothing here.
  thread_local std::vector<int> row, full, slot, measured_row;
  thread_local std::vector<uint32_t> picked;
  thread_local std::vector<float> azimuth, elevation;
  thread_local std::vector<std::size_t> count, start, next;
  thread_local std::vector<std::pair<float, float>> sorted, sort_scratch;
  thread_local std::vector<uint32_t> sort_count;
  thread_local std::vector<double> steps, gaps;
  thread_local std::vector<float> d_el, d_az;  // differences of floats: exact as floats
  thread_local detail::RowLookup rows_of;
  count.assign(static_cast<std::size_t>(g.rows), 0);
  const std::size_t n = c.size();
  const bool landed = landing && !landing->rows_from_rings && landing->code.size() == n &&
                      landing->cols == g.cols;
  // With a landing: the rows counted and last frame's measured rows gathered in one pass.
  MeasuredRowGuess& guess = row_guess;
  if (landed && guess.grid_rows != static_cast<std::size_t>(g.rows)) {
    guess.rows.clear();
    guess.grid_rows = static_cast<std::size_t>(g.rows);
  }
  const bool gathered = landed && !guess.rows.empty() &&
                        count_and_gather(*landing, guess, slot, start, next, sorted, count);
  // The landing's angles are in radians; angles_and_rows' in degrees, as the same float
  // product of the same fast angles.
  float to_deg = 1;
  const float *az = nullptr, *els = nullptr;
  if (landed) {
    if (!gathered) rows_of_landing(*landing, row, count);
    az = landing->azimuth_rad.data();
    els = landing->elevation_rad.data();
    to_deg = static_cast<float>(kDeg);
  } else {
    rows_of.prepare(g);
    angles_and_rows(c, rows_of, azimuth, elevation, row, count);
    az = azimuth.data();
    els = elevation.data();
  }
  full.clear();
  for (int u = 0; u < g.rows; ++u)
    if (count[static_cast<std::size_t>(u)] >= kMinPointsPerRow) full.push_back(u);
  out.rows_with_points = static_cast<int>(full.size());
  out.rows_spanned = full.empty() ? 0 : full.back() - full.front() + 1;
  const std::size_t measured = std::min(full.size(), kMaxRows);
  measured_row.resize(measured);
  for (std::size_t k = 0; k < measured; ++k) measured_row[k] = full[k * full.size() / measured];
  const bool guessed = gathered && measured_row == guess.rows;
  if (!guessed) {
    if (gathered) rows_of_landing(*landing, row, count);  // each point's row, to place them
    place_measured_rows(row.data(), n, az, els, to_deg, landed, measured_row, count, slot, start,
                        next, picked, sorted);
  }
  if (landed) {
    guess.taken += guessed;
    guess.rows = measured_row;
    guess.room.resize(measured);
    // An eighth more than this frame's count, and some: the next frame's row may hold more.
    for (std::size_t k = 0; k < measured; ++k) {
      const std::size_t m = count[static_cast<std::size_t>(measured_row[k])];
      guess.room[k] = m + m / 8 + 64;
    }
  }

  steps.clear();
  gaps.clear();
  for (std::size_t k = 0; k < measured; ++k) {
    const int u = measured_row[k];
    auto first = sorted.begin() + static_cast<std::ptrdiff_t>(start[k]);
    auto last = sorted.begin() + static_cast<std::ptrdiff_t>(next[k]);  // the points placed
    detail::sort_row(&*first, &*first + (last - first), sort_scratch, sort_count);
    const std::size_t m = static_cast<std::size_t>(last - first);
    d_el.resize(m);
    d_az.resize(m);
    std::size_t n_el = 0, n_az = 0;
    {
      const std::pair<float, float>* p = &*first;
      float* const de = d_el.data();
      float* const da = d_az.data();
      for (std::size_t j = 1; j < m; ++j) {
        de[n_el++] = std::abs(p[j].second - p[j - 1].second);
        const float d = p[j].first - p[j - 1].first;
        if (d > 1e-6) da[n_az++] = d;
      }
    }
    d_el.resize(n_el);
    d_az.resize(n_az);
    steps.push_back(detail::median_of_nonnegative(d_el) / row_spacing(u, g));
    if (!d_az.empty()) gaps.push_back(detail::median_of_nonnegative(d_az));
  }
  out.rows_measured = static_cast<int>(steps.size());
  out.row_elevation_step = median(steps);
  const double gap = median(gaps);
  out.returns_per_beam = gap > 0 ? (g.az_max_deg - g.az_min_deg) / gap : 0;
  if (c.has_ring()) measure_offset(c, out);
  return out;
}

template <class Cloud>
std::vector<FrameWarning> check_cloud_of(const Cloud& c, const FrameSetup& setup,
                                         const ProjectionStats& stats,
                                         const PointLanding* landing = nullptr) {
  std::vector<FrameWarning> out;
  check_intensity_values(c, out);
  check_layout(c, out);
  const ImageGeometry& g = setup.geometry;
  if (stats.points_in > 0) {
    const double share = static_cast<double>(stats.out_of_fov) / static_cast<double>(stats.points_in);
    if (share > kOutOfFovShare)
      out.push_back({"out_of_fov",
                     fmt::format("{} of the points lie outside the field of view (elevation {} to "
                                 "{}, azimuth {} to {} deg): wrong --sensor, or points not in the "
                                 "sensor's frame (--extrinsic)?",
                                 percent(share), g.el_min_deg, g.el_max_deg, g.az_min_deg,
                                 g.az_max_deg)});
  }
  const BeamStats b = measure_beams_of(c, g, landing);
  // Most rows between the lowest and the highest beam empty: more rows than beams. Then a row
  // holds part of one beam, and the spread of its elevations says nothing of several beams.
  // Rows and columns finer than the sensor are one finding, one message.
  const bool rows_finer = b.rows_with_points >= kMinRows &&
                          b.rows_with_points < (1.0 - kEmptyRowShare) * b.rows_spanned;
  std::string finer;
  if (rows_finer)
    finer = fmt::format("{} image rows, but only {} of the {} rows between the lowest and the "
                        "highest beam hold points: rows between beams stay empty; use no more "
                        "--rows than the sensor has beams, or its --sensor preset",
                        g.rows, b.rows_with_points, b.rows_spanned);
  if (b.rows_measured >= kMinRows && b.returns_per_beam > 0 &&
      g.cols > kFinerGridRatio * b.returns_per_beam)
    finer += fmt::format("{}{} image columns but about {:.0f} returns per beam: pixels between "
                         "returns stay empty; use --cols {:.0f} or fewer",
                         finer.empty() ? "" : "; ", g.cols, b.returns_per_beam, b.returns_per_beam);
  if (!finer.empty()) out.push_back({"grid_finer_than_sensor", std::move(finer)});
  if (b.rows_measured >= kMinRows) {
    if (!rows_finer && b.row_elevation_step > kRowStepLimit)
      out.push_back({"ring_elevation_spread",
                     fmt::format("neighbouring points of a row differ in elevation by {:.2f} of "
                                 "its beam spacing: several beams share each row (a sensor with "
                                 "more beams than --sensor {}?)",
                                 b.row_elevation_step, setup.sensor)});
  }
  if (b.rings_measured >= kMinRows && std::abs(b.origin_offset_m) > kOffsetLimitM)
    out.push_back({"ring_elevation_spread",
                   fmt::format("each ring's elevation changes with range as if the points' "
                               "origin were {:.2f} m {} the sensor's: points not in the sensor's "
                               "frame (--extrinsic \"0 0 {:.2f} 0 0 0\")?",
                               std::abs(b.origin_offset_m), b.origin_offset_m > 0 ? "below" : "above",
                               b.origin_offset_m)});
  return out;
}

template <class Cloud>
Status check_intensity_of(const Cloud& c, const FrameSetup& setup) {
  if (!setup.metric.gamma_ref) return {};
  if (!c.has_intensity_field)
    return fail(Errc::invalid_argument,
                "no intensity field, and the intensity multiplier (--gamma-ref) needs one: name "
                "it with --intensity-field, or leave --gamma-ref out");
  if (!setup.intensity_field.empty()) return {};
  if (auto value = constant_intensity(c))
    return fail(Errc::invalid_argument,
                fmt::format("every point's intensity is {}, and the intensity multiplier "
                            "(--gamma-ref) needs measured ones: name the field with "
                            "--intensity-field, or leave --gamma-ref out",
                            *value));
  return {};
}

}  // namespace

uint64_t detail::measured_row_guesses_taken() { return row_guess.taken; }

BeamStats measure_beams(const PointCloud& cloud, const ImageGeometry& geometry,
                        const PointLanding* landing) {
  return measure_beams_of(cloud, geometry, landing);
}

std::vector<FrameWarning> check_cloud(const PointCloud& cloud, const FrameSetup& setup,
                                      const ProjectionStats& stats, const PointLanding* landing) {
  return check_cloud_of(cloud, setup, stats, landing);
}

std::vector<FrameWarning> check_cloud(const PointRows& points, const FrameSetup& setup,
                                      const ProjectionStats& stats) {
  return check_cloud_of(detail::columns(points), setup, stats);
}

Status check_intensity(const PointCloud& cloud, const FrameSetup& setup) {
  return check_intensity_of(cloud, setup);
}

Status check_intensity(const PointRows& points, const FrameSetup& setup) {
  return check_intensity_of(detail::columns(points), setup);
}

}  // namespace lidarq
