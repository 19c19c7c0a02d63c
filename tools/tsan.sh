#!/usr/bin/env bash
# The online monitor's tests (threads: producer, staging, scoring, consumer) and scan's reader
# threads (test_scan_prefetch) under ThreadSanitizer. Most use the cpu backend and fake scorers; one runs two frames in flight on
# lavapipe (uninstrumented driver code, no reports from it so far). Builds build-tsan.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${LIDARQ_TSAN_BUILD:-$root/build-tsan}
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" "${launcher[@]}" \
  -DLIDARQ_BUILD_BENCH=OFF -DCMAKE_CXX_FLAGS=-fsanitize=thread \
  -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread >/dev/null
cmake --build "$build" -j"${JOBS:-2}" --target test_monitor test_scan_prefetch
cd "$build"
TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" \
VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json MESA_SHADER_CACHE_DISABLE=true \
LIDARQ_VALIDATION=1 ./tests/test_monitor
TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" ./tests/test_scan_prefetch
