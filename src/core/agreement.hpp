#pragma once
// Whether two scorings of one frame agree within the metric's documented tolerances
// (docs/METRIC.md §6): the check every backend is held to against the reference, shared by the
// tests and the metric fuzz target so that both hold every backend to the same rule.

#include <string>
#include <vector>

#include "lidarq/metric.hpp"

namespace lidarq {

/// What a cell is before any of its numbers: no return, a contribution that is not finite, or
/// a finite one. Backends must agree on it exactly.
enum class CellState { empty, non_finite, ok };
const char* to_string(CellState s);
CellState cell_state(const FrameScore& f, std::size_t cell, IntensityMode mode);

/// How far a float32 backend may be from the double reference.
struct Tolerances {
  double moran = 1e-4;                // |dI| and |d(K I)| per cell (relative above 1)
  double score = 1e-5;                // |dscore| (relative above 1)
  double multiplier = 1e-5;           // |dK| / K
  double mean_intensity = 1e-5;       // |d mean| / (1 + |mean|)
};

/// One way two scorings differ: in kind (status, occupancy, a cell's n or state, a NaN on one
/// side only), which no input excuses, or in a value beyond the tolerances.
struct Disagreement {
  bool in_value = false;
  std::string what;
};

/// Every way `got` differs from `want`, at most `max_count` of them (empty: they agree).
std::vector<Disagreement> disagreements(const FrameScore& want, const FrameScore& got,
                                        const MetricConfig& config, const Tolerances& tol = {},
                                        std::size_t max_count = 8);

}  // namespace lidarq
