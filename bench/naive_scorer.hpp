#pragma once
// The paper's scheme as a plain loop, the baseline the fast paths are measured against: one
// cell at a time, every ordered pair of valid pixels visited, in float; on one thread
// ("naive") or with the cells spread over every core ("naive-mt", the fair baseline for the
// multithreaded paths).

#include <memory>

#include "lidarq/scorer.hpp"

namespace lidarq::bench {

/// `threads` workers (0: one per core; 1: the single-threaded loop).
std::unique_ptr<Scorer> make_naive_scorer(int threads = 1);

}  // namespace lidarq::bench
