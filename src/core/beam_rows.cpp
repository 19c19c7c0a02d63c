#include "core/beam_rows.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

namespace lidarq::detail {

int row_of_elevation_deg(double el, const ImageGeometry& g) {
  if (el > g.el_max_deg || el < g.el_min_deg) return -1;
  const auto& t = g.row_elevation_deg;
  if (t.empty()) return std::clamp(static_cast<int>((g.el_max_deg - el) / g.delta_el()), 0, g.rows - 1);
  // t is decreasing: the first entry not above el, or its upper neighbour.
  auto it = std::lower_bound(t.begin(), t.end(), el, [](double a, double b) { return a > b; });
  if (it == t.end()) return g.rows - 1;
  if (it != t.begin() && std::abs(*(it - 1) - el) < std::abs(*it - el)) --it;
  return static_cast<int>(it - t.begin());
}

void RowLookup::prepare(const ImageGeometry& g) {
  if (ready_ && g.rows == g_.rows && g.el_max_deg == g_.el_max_deg &&
      g.el_min_deg == g_.el_min_deg && g.row_elevation_deg == g_.row_elevation_deg)
    return;
  g_ = g;
  ready_ = true;
  bins_.clear();
  if (g.row_elevation_deg.empty()) return;  // uniform rows: the definition is a division
  constexpr std::size_t kBins = 8192;
  constexpr double kSlack = 1e-9;  // degrees; the bin index's rounding is ~1e-13
  const double width = (g.el_max_deg - g.el_min_deg) / kBins;
  scale_ = 1.0 / width;
  last_ = static_cast<double>(kBins - 1);
  bins_.resize(kBins);
  for (std::size_t b = 0; b < kBins; ++b) {
    const double lo = g.el_min_deg + static_cast<double>(b) * width - kSlack;
    const double hi = g.el_min_deg + static_cast<double>(b + 1) * width + kSlack;
    const int a = row_of_elevation_deg(std::max(lo, g.el_min_deg), g);
    const int c = row_of_elevation_deg(std::min(hi, g.el_max_deg), g);
    bins_[b] = static_cast<int16_t>(a == c ? a : -1);
  }
}

std::size_t RowLookup::edge_bins() const {
  return static_cast<std::size_t>(std::count(bins_.begin(), bins_.end(), int16_t{-1}));
}

namespace {

// A row in scan order is a few ascending runs of azimuths: one drop at the seam (from +180
// to -180, where the sweep began), a sweep a little over a turn, a few points a step out of
// place. KITTI's rows have 2 to 12 descents in 2,000 points. Such a row is sorted by merging
// its runs pairwise, a pass over the row per halving of their number. False, the row left as
// it was, when it has more than kMaxRuns runs: the caller sorts it the general way.
bool sort_by_runs(std::pair<float, float>* first, std::pair<float, float>* last,
                  std::vector<std::pair<float, float>>& scratch) {
  constexpr std::size_t kMaxRuns = 32;
  const auto n = static_cast<std::size_t>(last - first);
  std::array<std::size_t, kMaxRuns + 1> start{};
  std::size_t runs = 1;
  for (std::size_t i = 1; i < n; ++i)
    if (first[i] < first[i - 1]) {
      if (runs == kMaxRuns) return false;
      start[runs++] = i;
    }
  start[runs] = n;
  if (runs == 1) return true;
  scratch.resize(n);
  std::pair<float, float>* from = first;
  std::pair<float, float>* to = scratch.data();
  while (runs > 1) {
    std::size_t merged = 0;
    for (std::size_t r = 0; r < runs; r += 2) {
      if (r + 1 < runs)
        std::merge(from + start[r], from + start[r + 1], from + start[r + 1], from + start[r + 2],
                   to + start[r]);
      else
        std::copy(from + start[r], from + start[r + 1], to + start[r]);
      start[merged++] = start[r];
    }
    start[merged] = n;
    runs = merged;
    std::swap(from, to);
  }
  if (from != first) std::copy(from, from + n, first);
  return true;
}

}  // namespace

void sort_row(std::pair<float, float>* first, std::pair<float, float>* last,
              std::vector<std::pair<float, float>>& scratch, std::vector<uint32_t>& count) {
  constexpr std::size_t kBuckets = 4096;
  const auto n = static_cast<std::size_t>(last - first);
  if (n < 64) {
    std::sort(first, last);
    return;
  }
  if (sort_by_runs(first, last, scratch)) return;
  auto bucket = [](float az) {
    const double b = (static_cast<double>(az) + 180.0) * (kBuckets / 360.0);
    return static_cast<std::size_t>(std::clamp(b, 0.0, kBuckets - 1.0));
  };
  count.assign(kBuckets + 1, 0);
  uint32_t fullest = 0;
  for (auto* p = first; p != last; ++p) fullest = std::max(fullest, ++count[bucket(p->first) + 1]);
  // The insertion sort moves each point past the points of its bucket before it: linear while
  // buckets hold a few points (a row's are spread over its 360 degrees), quadratic if one
  // holds many (a sensor at standstill: one azimuth). Then the comparison sort.
  constexpr uint32_t kMaxBucket = 32;
  if (fullest > kMaxBucket) {
    std::sort(first, last);
    return;
  }
  for (std::size_t b = 0; b < kBuckets; ++b) count[b + 1] += count[b];
  scratch.resize(n);
  for (auto* p = first; p != last; ++p) scratch[count[bucket(p->first)]++] = *p;
  for (std::size_t i = 1; i < n; ++i) {
    const auto v = scratch[i];
    std::size_t j = i;
    for (; j > 0 && v < scratch[j - 1]; --j) scratch[j] = scratch[j - 1];
    scratch[j] = v;
  }
  std::copy(scratch.begin(), scratch.end(), first);
}

float median_of_nonnegative(std::vector<float>& v) {
  if (v.empty()) return 0;
  thread_local std::vector<uint32_t> key_store;
  thread_local std::vector<uint32_t> count_store;
  key_store.resize(v.size());
  count_store.resize(1u << 12);
  uint32_t* const keys = key_store.data();  // plain pointers: no TLS lookup in the loops
  uint32_t* const count = count_store.data();
  std::memcpy(keys, v.data(), v.size() * sizeof(float));
  std::size_t rank = v.size() / 2;
  std::size_t n = v.size();
  // Bits 30..21 (bit 31, the sign, is 0), 20..10, 9..0: the bucket of the wanted rank at each
  // level, then only its keys. The first level counts into four histograms, key i in the
  // (i % 4)th: a row's steps share their top bits, and one counter incremented key after key
  // would wait on its own last store each time; below it the keys are spread. Keys are kept
  // without a branch, which a mix of kept and not would mispredict.
  for (const int shift : {21, 10, 0}) {
    const uint32_t buckets = shift == 10 ? 1u << 11 : 1u << 10;
    const uint32_t mask = buckets - 1;
    const uint32_t copies = shift == 21 ? 4 : 1;
    std::fill(count, count + copies * buckets, 0u);
    std::size_t i = 0;
    if (copies == 4)
      for (; i + 4 <= n; i += 4) {
        ++count[(keys[i] >> shift) & mask];
        ++count[buckets + ((keys[i + 1] >> shift) & mask)];
        ++count[2 * buckets + ((keys[i + 2] >> shift) & mask)];
        ++count[3 * buckets + ((keys[i + 3] >> shift) & mask)];
      }
    for (; i < n; ++i) ++count[(keys[i] >> shift) & mask];
    for (uint32_t c = 1; c < copies; ++c)
      for (uint32_t k = 0; k < buckets; ++k) count[k] += count[c * buckets + k];
    uint32_t b = 0;
    while (rank >= count[b]) rank -= count[b++];
    std::size_t kept = 0;
    for (i = 0; i < n; ++i) {
      const uint32_t k = keys[i];
      keys[kept] = k;
      kept += ((k >> shift) & mask) == b;
    }
    n = kept;
    if (n == 1) break;
  }
  float out;
  std::memcpy(&out, &keys[0], sizeof out);  // after the last level the n keys are equal
  return out;
}

}  // namespace lidarq::detail
