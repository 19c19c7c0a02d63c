#pragma once
// Counts every operator new of a process that links alloc_counter.cpp (the benchmark, and
// test_frame_reader), which replaces it: allocations per frame, for the e2e cases and the test.
// Outside a sanitizer build it counts every malloc-family call as well (C code's, a driver's).

#include <cstdint>
#include <optional>

namespace lidarq::bench {

/// operator new calls so far, on every thread.
uint64_t allocation_count();
/// malloc, calloc, realloc and the aligned forms so far, on every thread, operator new's among
/// them; nullopt in a sanitizer build (its runtime owns malloc).
std::optional<uint64_t> heap_allocation_count();
/// Minor page faults of the process so far (getrusage).
long minor_page_faults();

}  // namespace lidarq::bench
