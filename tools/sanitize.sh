#!/usr/bin/env bash
# The whole test suite under AddressSanitizer (leaks included) and UndefinedBehaviorSanitizer,
# on lavapipe with the validation layers, as CI runs it:
#   tools/sanitize.sh [CTEST_ARGS...]      e.g. tools/sanitize.sh -R Resources
# Configures and builds build-asan (library, CLI, tests; no benchmarks: they time, they do not
# test), then runs ctest. Reports from code that is not ours (Mesa, the loader, the layers) are
# suppressed in tools/sanitizers/, each with its reason; any other report fails the test it
# happens in.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
build=${LIDARQ_ASAN_BUILD:-$root/build-asan}
supp=$root/tools/sanitizers

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
# LIDARQ_CMAKE_ARGS: extra configure arguments (CI's -DLIDARQ_WERROR=ON).
# -O1 -g1 (ASan's advice, and line tables only): half the compile time of -O2 -g on these
# files (tools/lidarq/scan.cpp: 98 s against 211 s on a loaded 2-core machine), and reports
# still name functions, files and lines.
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" "${launcher[@]}" \
  -DLIDARQ_SANITIZE=ON -DLIDARQ_BUILD_BENCH=OFF ${LIDARQ_CMAKE_ARGS:-} >/dev/null
cmake --build "$build" -j"${JOBS:-2}"

# halt_on_error: the first report ends the process, so the test fails where it happened.
# detect_leaks: LeakSanitizer at exit of every test binary and of every `lidarq` it runs.
export ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:abort_on_error=0:check_initialization_order=1:strict_init_order=1:detect_stack_use_after_return=0
export LSAN_OPTIONS=suppressions=$supp/lsan.supp:print_suppressions=0
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:suppressions=$supp/ubsan.supp
export VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
# The validation layer stays on, but without its synchronization validation, which leaks
# (in the layer; LeakSanitizer sees it only after the layer is unloaded, unsymbolised). The
# plain suite (tools/test.sh) runs with it.
export LIDARQ_SYNC_VALIDATION=0

start=$(date +%s)
ctest --test-dir "$build" -j"${JOBS:-2}" --output-on-failure --timeout 900 "$@"
echo "sanitize.sh: ctest passed in $(( $(date +%s) - start )) s"
