#pragma once
// Counts every operator new of a process that links alloc_counter.cpp (the benchmark, and
// test_frame_reader), which replaces it: allocations per frame, for the e2e cases and the test.

#include <cstdint>

namespace lidarq::bench {

/// operator new calls so far, on every thread.
uint64_t allocation_count();
/// Minor page faults of the process so far (getrusage).
long minor_page_faults();

}  // namespace lidarq::bench
