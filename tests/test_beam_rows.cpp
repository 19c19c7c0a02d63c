// The input checks' fast per-point steps (src/core/beam_rows.*) give the definition's answers:
// the row table the nearest-beam search's row for every elevation, on every preset, at and
// around every decision edge and bin edge; the row sort std::sort's order, ties included.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "core/beam_rows.hpp"
#include "lidarq/sensors.hpp"

namespace lidarq::detail {
namespace {

// Elevations where a wrong table would show: each decision edge (halfway between beams) and
// each beam, a few float steps either side (the checks' elevations are floats), the field of
// view's ends, and random ones.
std::vector<double> hard_elevations(const ImageGeometry& g) {
  std::vector<double> out;
  auto around = [&](double v) {
    float f = static_cast<float>(v);
    for (int k = 0; k < 4; ++k) f = std::nextafter(f, -1e9f);
    for (int k = 0; k < 9; ++k, f = std::nextafter(f, 1e9f)) out.push_back(f);
    out.push_back(v);
  };
  const auto& t = g.row_elevation_deg;
  for (std::size_t k = 0; k < t.size(); ++k) {
    around(t[k]);
    if (k + 1 < t.size()) around(0.5 * (t[k] + t[k + 1]));
  }
  around(g.el_max_deg);
  around(g.el_min_deg);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> any(g.el_min_deg - 1, g.el_max_deg + 1);
  for (int k = 0; k < 200000; ++k) out.push_back(static_cast<float>(any(rng)));
  return out;
}

TEST(BeamRows, TableGivesTheNearestBeamSearchsRowEverywhereOnEveryPreset) {
  int tables = 0;
  for (const std::string& name : sensor_names()) {
    auto preset = sensor_preset(name);
    ASSERT_TRUE(preset) << name;
    const ImageGeometry& g = preset->geometry;
    RowLookup lookup;
    lookup.prepare(g);
    if (!g.row_elevation_deg.empty()) {
      ++tables;
      // Some bins straddle an edge (those points take the definition's path), few do.
      EXPECT_GT(lookup.edge_bins(), 0u) << name;
      EXPECT_LT(lookup.edge_bins(), 8192u / 10) << name;
    }
    std::size_t checked = 0;
    for (double el : hard_elevations(g)) {
      ASSERT_EQ(lookup.row(el), row_of_elevation_deg(el, g)) << name << " at " << el;
      ++checked;
    }
    EXPECT_GT(checked, 200000u);
  }
  EXPECT_GT(tables, 0) << "no preset has a beam table: the table path went untested";
}

TEST(BeamRows, TableFollowsAChangeOfGeometry) {
  auto hdl64 = sensor_preset("hdl64"), hdl32 = sensor_preset("hdl32");
  ASSERT_TRUE(hdl64 && hdl32);
  RowLookup lookup;
  for (const ImageGeometry* g : {&hdl64->geometry, &hdl32->geometry, &hdl64->geometry}) {
    lookup.prepare(*g);
    for (double el : hard_elevations(*g)) ASSERT_EQ(lookup.row(el), row_of_elevation_deg(el, *g));
  }
}

TEST(BeamRows, SortRowGivesStdSortsOrderTiesAndBucketEdgesIncluded) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> az(-180.0f, 180.0f), el(-25.0f, 3.0f);
  std::vector<std::pair<float, float>> scratch;
  std::vector<uint32_t> count;
  for (int n : {0, 1, 5, 63, 64, 65, 2000, 30000}) {
    std::vector<std::pair<float, float>> v(static_cast<std::size_t>(n));
    for (auto& p : v) p = {az(rng), el(rng)};
    // Ties in azimuth (sorted then by elevation), the ends of the range, and azimuths on the
    // edges of the counting sort's buckets (360 / 4096 degrees apart).
    for (std::size_t i = 0; i + 1 < v.size(); i += 7) v[i + 1].first = v[i].first;
    if (n > 10) {
      v[2] = {-180.0f, 1.0f};
      v[3] = {180.0f, -1.0f};
      v[4] = {static_cast<float>(-180.0 + 360.0 / 4096 * 17), 0.5f};
      v[5] = {std::nextafter(v[4].first, -1e9f), 0.5f};
    }
    auto want = v;
    std::sort(want.begin(), want.end());
    sort_row(v.data(), v.data() + v.size(), scratch, count);
    EXPECT_EQ(v, want) << n << " points";
  }
  // Rows in scan order, as a sensor gives them: ascending azimuths from somewhere in the
  // sweep round past the seam, a few points a step or more out of place, ties; and the same
  // reversed (a sweep the other way, which takes the general path); many swaps make more
  // runs than are merged, which takes it too.
  for (int n : {64, 100, 2000, 30000}) {
    for (int shuffled : {0, 3, 50, n / 4}) {
      std::vector<std::pair<float, float>> v(static_cast<std::size_t>(n));
      const float start = az(rng);
      for (int i = 0; i < n; ++i) {
        float a = start + 360.0f * static_cast<float>(i) / static_cast<float>(n);
        if (a > 180.0f) a -= 360.0f;
        v[static_cast<std::size_t>(i)] = {a, el(rng)};
      }
      std::uniform_int_distribution<int> at(0, n - 1), step(1, 40);
      for (int k = 0; k < shuffled; ++k) {
        const int i = at(rng);
        std::swap(v[static_cast<std::size_t>(i)], v[static_cast<std::size_t>(std::min(n - 1, i + step(rng)))]);
      }
      if (n > 10) v[7].first = v[6].first;  // a tie in azimuth
      for (int reversed : {0, 1}) {
        if (reversed) std::reverse(v.begin(), v.end());
        auto want = v;
        std::sort(want.begin(), want.end());
        auto got = v;
        sort_row(got.data(), got.data() + got.size(), scratch, count);
        EXPECT_EQ(got, want) << n << " points in scan order, " << shuffled << " swaps"
                             << (reversed ? ", reversed" : "");
      }
    }
  }
  // Exactly as many runs as are merged, and one more (the general path): both sorted.
  for (int runs : {32, 33}) {
    std::vector<std::pair<float, float>> v;
    for (int r = 0; r < runs; ++r)
      for (int k = 0; k < 10; ++k) v.push_back({static_cast<float>(10 * (runs - r) + k), 0.0f});
    auto want = v;
    std::sort(want.begin(), want.end());
    sort_row(v.data(), v.data() + v.size(), scratch, count);
    EXPECT_EQ(v, want) << runs << " runs";
  }
  // A row at one azimuth (a sensor at standstill): one bucket holds every point, which the
  // insertion sort would take quadratic time over; sorted all the same.
  for (int n : {33, 5000}) {
    std::vector<std::pair<float, float>> v(static_cast<std::size_t>(n));
    for (auto& p : v) p = {12.5f, el(rng)};
    auto want = v;
    std::sort(want.begin(), want.end());
    sort_row(v.data(), v.data() + v.size(), scratch, count);
    EXPECT_EQ(v, want) << n << " points at one azimuth";
  }
}

TEST(BeamRows, MedianOfNonnegativeIsNthElementsAtHalf) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> small(0.0f, 0.02f), wide(0.0f, 400.0f);
  std::vector<float> v;
  EXPECT_EQ(median_of_nonnegative(v), 0.0f);
  for (int n : {1, 2, 3, 4, 17, 1000, 2001, 50000}) {
    for (int kind = 0; kind < 4; ++kind) {
      v.resize(static_cast<std::size_t>(n));
      for (std::size_t i = 0; i < v.size(); ++i) {
        switch (kind) {
          case 0: v[i] = small(rng); break;
          case 1: v[i] = wide(rng); break;
          case 2: v[i] = static_cast<float>(static_cast<int>(wide(rng)) % 5) * 0.25f; break;  // ties, zeros
          default: v[i] = i % 3 ? std::numeric_limits<float>::denorm_min() * static_cast<float>(i % 7)
                                : small(rng);
        }
      }
      auto want = v;
      std::nth_element(want.begin(), want.begin() + n / 2, want.end());
      EXPECT_EQ(median_of_nonnegative(v), want[static_cast<std::size_t>(n / 2)])
          << n << " values of kind " << kind;
    }
  }
}

}  // namespace
}  // namespace lidarq::detail
