#pragma once
// The counters every timed e2e case reports: allocations (operator new: allocs/frame; every
// malloc-family call of the process, C libraries and the Vulkan driver included:
// heap_allocs/frame) and minor page faults a frame in its timed loop (alloc_counter.hpp counts
// them).

#include <benchmark/benchmark.h>

#include <cstdint>

#include "alloc_counter.hpp"

namespace lidarq::bench {

/// Taken before a timed loop; report() sets allocs/frame and faults/frame over `frames`.
struct Usage {
  uint64_t allocs = allocation_count();
  std::optional<uint64_t> heap = heap_allocation_count();
  long faults = minor_page_faults();
  void report(benchmark::State& state, double frames) const {
    if (frames <= 0) return;
    state.counters["allocs/frame"] = static_cast<double>(allocation_count() - allocs) / frames;
    if (auto now = heap_allocation_count(); now && heap)
      state.counters["heap_allocs/frame"] = static_cast<double>(*now - *heap) / frames;
    state.counters["faults/frame"] = static_cast<double>(minor_page_faults() - faults) / frames;
  }
};

}  // namespace lidarq::bench
