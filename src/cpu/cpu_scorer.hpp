#pragma once
// The `cpu` backend: the metric on the host's cores, exact, in the matrix form (README.md).

#include <memory>

#include "lidarq/scorer.hpp"

namespace lidarq {

/// A multithreaded, vectorised host scorer; `threads` 0 means one per hardware thread.
std::unique_ptr<Scorer> make_cpu_scorer(int threads = 0);

}  // namespace lidarq
