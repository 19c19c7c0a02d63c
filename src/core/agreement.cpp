#include "core/agreement.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace lidarq {
namespace {

// |got - want| within tol, relative to |want| above 1.
bool within(double got, double want, double tol) {
  return std::abs(got - want) <= tol * std::max(1.0, std::abs(want));
}

}  // namespace

const char* to_string(CellState s) {
  switch (s) {
    case CellState::empty: return "empty";
    case CellState::non_finite: return "non-finite";
    case CellState::ok: return "finite";
  }
  return "?";
}

CellState cell_state(const FrameScore& f, std::size_t cell, IntensityMode mode) {
  if (f.n[cell] <= 0) return CellState::empty;
  return std::isfinite(combine(f.moran[cell], f.multiplier[cell], mode)) ? CellState::ok
                                                                         : CellState::non_finite;
}

std::vector<Disagreement> disagreements(const FrameScore& want, const FrameScore& got,
                                        const MetricConfig& config, const Tolerances& tol,
                                        std::size_t max_count) {
  std::vector<Disagreement> out;
  auto note = [&](std::string line) {
    if (out.size() < max_count) out.push_back({false, std::move(line)});
  };
  auto note_value = [&](std::string line) {
    if (out.size() < max_count) out.push_back({true, std::move(line)});
  };
  if (got.status != want.status)
    note(fmt::format("status {} vs {}", to_string(got.status), to_string(want.status)));
  if (got.cells_occupied != want.cells_occupied)
    note(fmt::format("{} occupied cells vs {}", got.cells_occupied, want.cells_occupied));
  if (got.n.size() != want.n.size() || got.moran.size() != want.moran.size() ||
      got.multiplier.size() != want.multiplier.size() ||
      got.mean_intensity.size() != want.mean_intensity.size()) {
    note(fmt::format("{} cells vs {}", got.n.size(), want.n.size()));
    return out;
  }
  for (std::size_t c = 0; c < want.n.size(); ++c) {
    const CellState sw = cell_state(want, c, config.intensity);
    const CellState sg = cell_state(got, c, config.intensity);
    if (got.n[c] != want.n[c] || sg != sw) {
      note(fmt::format("cell {}: n {} ({}) vs {} ({})", c, got.n[c], to_string(sg), want.n[c],
                       to_string(sw)));
      continue;
    }
    if (std::isnan(got.mean_intensity[c]) != std::isnan(want.mean_intensity[c]))
      note(fmt::format("cell {}: mean intensity {} vs {}", c, got.mean_intensity[c],
                       want.mean_intensity[c]));
    if (sw != CellState::ok) continue;
    const double kw = combine(want.moran[c], want.multiplier[c], config.intensity);
    const double kg = combine(got.moran[c], got.multiplier[c], config.intensity);
    if (!within(got.moran[c], want.moran[c], tol.moran) || !within(kg, kw, tol.moran))
      note_value(fmt::format("cell {} (n {}): I {:.9g} vs {:.9g}, K*I {:.9g} vs {:.9g}", c, want.n[c],
                       got.moran[c], want.moran[c], kg, kw));
    if (std::abs(got.multiplier[c] - want.multiplier[c]) > tol.multiplier * want.multiplier[c])
      note_value(fmt::format("cell {}: K {:.9g} vs {:.9g}", c, got.multiplier[c], want.multiplier[c]));
    const double gw = want.mean_intensity[c], gg = got.mean_intensity[c];
    if (!std::isnan(gw) && std::abs(gg - gw) > tol.mean_intensity * (1 + std::abs(gw)))
      note_value(fmt::format("cell {}: mean intensity {:.9g} vs {:.9g}", c, gg, gw));
  }
  if (got.score.has_value() != want.score.has_value())
    note(fmt::format("score {} vs {}", got.score ? fmt::format("{}", *got.score) : "null",
                     want.score ? fmt::format("{}", *want.score) : "null"));
  else if (want.score && !within(*got.score, *want.score, tol.score))
    note_value(fmt::format("score {:.9g} vs {:.9g}", *got.score, *want.score));
  return out;
}

}  // namespace lidarq
