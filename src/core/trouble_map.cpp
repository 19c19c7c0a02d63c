// The trouble map of trouble_map.hpp and the phrase a state change carries.

#include "lidarq/trouble_map.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace lidarq {

namespace {

// A sector or band stands out when its share is at least this and this many times the frame's.
constexpr double kStandOutShare = 0.3;
constexpr double kStandOutRatio = 1.5;
constexpr double kBlockedShare = 0.95;  // no returns in nearly every pixel of the sector

int sector_of(double azimuth_deg) {
  const double a = std::fmod(azimuth_deg + 22.5 + 720.0, 360.0);
  return std::clamp(static_cast<int>(a / 45.0), 0, kSectors - 1);
}

Band band_of(double elevation_deg) {
  if (elevation_deg < kHorizonBelowDeg) return Band::ground;
  if (elevation_deg > kHorizonAboveDeg) return Band::sky;
  return Band::horizon;
}

double share(int part, int whole) { return whole > 0 ? static_cast<double>(part) / whole : NAN; }

// Appends "sector 3", "sectors 2-4", "sectors 1, 5-6": the flagged sectors as runs (8 wraps
// to 1). Into the caller's string, with no container of its own: a stream of frames whose
// phrases fit the string's capacity allocates nothing here.
void append_sector_list(const std::array<bool, kSectors>& on, std::string& out) {
  int start = 0;  // a sector that is off, so no run wraps past it
  while (start < kSectors && on[start]) ++start;
  if (start == kSectors) {
    out += "all sectors";
    return;
  }
  std::array<std::pair<int, int>, kSectors> runs{};
  int n = 0, count = 0;
  for (int k = 1; k <= kSectors; ++k) {
    const int s = (start + k) % kSectors;
    if (!on[s]) continue;
    ++count;
    // A run stops at sector 8: "5-8, 1" reads better than "5-1".
    if (n > 0 && runs[n - 1].second + 1 == s) runs[n - 1].second = s;
    else runs[n++] = {s, s};
  }
  out += count == 1 ? "sector " : "sectors ";
  for (int i = 0; i < n; ++i) {
    const auto [a, b] = runs[i];
    if (i > 0) out += ", ";
    out += static_cast<char>('1' + a);  // sectors are 1..8: one digit
    if (a != b) {
      out += '-';
      out += static_cast<char>('1' + b);
    }
  }
}

}  // namespace

const char* to_string(Band band) {
  switch (band) {
    case Band::ground: return "ground";
    case Band::horizon: return "horizon";
    case Band::sky: return "sky";
  }
  return "?";
}

TroubleMap trouble_map(const FrameScore& f, const RangeImage& image, const MetricConfig& config) {
  return trouble_map(f, image.geometry, config, no_return_by_sector(image));
}

std::array<double, kSectors> no_return_by_sector(const RangeImage& image) {
  const ImageGeometry& g = image.geometry;
  std::array<int, kSectors> empty_s{}, pix_s{};
  // A sector's columns are runs of neighbouring columns (a few: the sector behind the sensor
  // wraps), so each row is counted run by run, as the image lies in memory, in loops the
  // compiler vectorises (a counter per pixel, picked by a per-column sector table, was ~3 % of
  // a scan). Kept per thread: a stream of frames allocates nothing here.
  struct Run { int begin, end, sector; };
  thread_local std::vector<Run> runs;
  runs.clear();
  for (int v = 0; v < g.cols; ++v) {
    const int sector = sector_of(g.col_angle(v));
    pix_s[static_cast<std::size_t>(sector)] += g.rows;
    if (!runs.empty() && runs.back().sector == sector && runs.back().end == v) ++runs.back().end;
    else runs.push_back({v, v + 1, sector});
  }
  for (int u = 0; u < g.rows; ++u) {
    const float* row = image.range.data() + static_cast<std::size_t>(u) * g.cols;
    for (const Run& r : runs) {
      int empty = 0;
      for (int v = r.begin; v < r.end; ++v) empty += !(row[v] > 0);
      empty_s[static_cast<std::size_t>(r.sector)] += empty;
    }
  }
  std::array<double, kSectors> out{};
  for (int s = 0; s < kSectors; ++s) out[s] = share(empty_s[s], pix_s[s]);
  return out;
}

TroubleMap trouble_map(const FrameScore& f, const ImageGeometry& g, const MetricConfig& config,
                       const std::array<double, kSectors>& no_return) {
  TroubleMap m;
  const GridShape& grid = f.grid;
  std::array<int, kSectors> low_s{}, occ_s{};
  std::array<int, 3> low_b{}, occ_b{};
  // Each cell row's band by its mean row elevation; when no mean falls within the horizon band
  // (cells taller than it: 16 rows of an Ouster are ~5.7 degrees), the cell rows whose rows
  // reach into it are the horizon, so that band is not empty by the grid alone.
  thread_local std::vector<Band> band_of_row;
  thread_local std::vector<char> reaches_horizon;
  band_of_row.assign(static_cast<std::size_t>(std::max(grid.rows, 0)), Band::ground);
  reaches_horizon.assign(band_of_row.size(), 0);
  bool horizon = false;
  for (int cu = 0; cu < grid.rows; ++cu) {
    double el = 0, top = -INFINITY, bottom = INFINITY;
    for (int r = 0; r < grid.cell_rows; ++r) {
      const double a = g.row_angle(cu * grid.cell_rows + r);
      el += a;
      top = std::max(top, a);
      bottom = std::min(bottom, a);
    }
    const auto k = static_cast<std::size_t>(cu);
    band_of_row[k] = band_of(el / grid.cell_rows);
    horizon |= band_of_row[k] == Band::horizon;
    reaches_horizon[k] = top >= kHorizonBelowDeg && bottom <= kHorizonAboveDeg;
  }
  if (!horizon)
    for (std::size_t k = 0; k < band_of_row.size(); ++k)
      if (reaches_horizon[k]) band_of_row[k] = Band::horizon;
  for (int cu = 0; cu < grid.rows; ++cu) {
    const auto band = static_cast<std::size_t>(band_of_row[static_cast<std::size_t>(cu)]);
    for (int cv = 0; cv < grid.cols; ++cv) {
      const std::size_t c = static_cast<std::size_t>(cu) * grid.cols + cv;
      const double centre = g.az_max_deg - (cv + 0.5) * grid.cell_cols * g.delta_az();
      const auto sector = static_cast<std::size_t>(sector_of(centre));
      if (c < f.n.size() && f.n[c] > 0) {
        const double term = combine(f.moran[c], f.multiplier[c], config.intensity);
        const bool low = std::isfinite(term) && term < kLowCellTerm;
        ++occ_s[sector];
        ++occ_b[band];
        low_s[sector] += low;
        low_b[band] += low;
        m.low_cells += low;
        ++m.occupied_cells;
      }
    }
  }
  for (int s = 0; s < kSectors; ++s) m.low_by_sector[s] = share(low_s[s], occ_s[s]);
  m.no_return_by_sector = no_return;
  for (int b = 0; b < 3; ++b) m.low_by_band[b] = share(low_b[b], occ_b[b]);
  return m;
}

std::string trouble_phrase(const TroubleMap& m) {
  std::string out;
  trouble_phrase_into(m, out);
  return out;
}

void trouble_phrase_into(const TroubleMap& m, std::string& out) {
  out.clear();
  const double overall = share(m.low_cells, m.occupied_cells);
  auto stands_out = [&](double s) {
    return std::isfinite(s) && s >= kStandOutShare &&
           (s >= kStandOutRatio * overall || overall >= kStandOutShare);
  };
  std::array<bool, kSectors> low{}, blocked{};
  bool any_low = false, any_blocked = false;
  for (int s = 0; s < kSectors; ++s) {
    low[s] = stands_out(m.low_by_sector[s]);
    blocked[s] = std::isfinite(m.no_return_by_sector[s]) && m.no_return_by_sector[s] >= kBlockedShare;
    any_low |= low[s];
    any_blocked |= blocked[s];
  }
  if (any_low) {
    out += "rain-like scatter in ";
    append_sector_list(low, out);
    int worst = -1;
    for (int b = 0; b < 3; ++b)
      if (stands_out(m.low_by_band[b]) && (worst < 0 || m.low_by_band[b] > m.low_by_band[worst]))
        worst = b;
    if (worst >= 0) {
      out += ", ";
      out += to_string(static_cast<Band>(worst));
      out += " band";
    }
  }
  const bool all_blocked = std::all_of(blocked.begin(), blocked.end(), [](bool b) { return b; });
  if (any_blocked && !all_blocked) {
    if (!out.empty()) out += "; ";
    out += "no returns in ";
    append_sector_list(blocked, out);
    out += " (blocked window?)";
  }
}

}  // namespace lidarq
