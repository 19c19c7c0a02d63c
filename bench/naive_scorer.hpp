#pragma once
// The paper's scheme as a plain loop, the baseline the fast paths are measured against: one
// cell at a time, single-threaded, every ordered pair of valid pixels visited, in float.

#include <memory>

#include "lidarq/scorer.hpp"

namespace lidarq::bench {

std::unique_ptr<Scorer> make_naive_scorer();

}  // namespace lidarq::bench
