#!/usr/bin/env bash
# Runs every libFuzzer target (fuzz/README.md) for a bounded time and fails on any finding.
#   tools/fuzz.sh [SECONDS [TARGET...]]     SECONDS per target (default 60); TARGET: pcd ply ...
# Configures and builds build-fuzz with clang, ASan and UBSan; seeds come from the project's
# own writers (fuzz_make_seeds); each target's corpus grows in build-fuzz/fuzz-corpus/<t>
# across runs, and a finding is written to build-fuzz/fuzz-findings/<t>-crash-... with the
# command that reproduces it.
set -euo pipefail

seconds=${1:-60}
shift || true
root=$(cd "$(dirname "$0")/.." && pwd)
build=${LIDARQ_FUZZ_BUILD:-$root/build-fuzz}
all=(pcd ply bin csv npy label elevations metric pointcloud2 ros1_bag mcap rosbag2 capture velodyne ouster)
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=("${all[@]}")

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
# The compiler only on first configure: naming it again on a configured tree would wipe it.
compiler=()
[ -f "$build/CMakeCache.txt" ] || compiler=(-DCMAKE_CXX_COMPILER="${CXX:-clang++}")
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo "${compiler[@]}" \
  "${launcher[@]}" -DLIDARQ_FUZZ=ON -DLIDARQ_SANITIZE=ON -DLIDARQ_BUILD_TESTS=OFF \
  -DLIDARQ_BUILD_BENCH=OFF ${LIDARQ_CMAKE_ARGS:-} >/dev/null  # CI's -DLIDARQ_WERROR=ON
cmake --build "$build" -j"${JOBS:-2}" --target fuzz_make_seeds "${targets[@]/#/fuzz_}"

seeds=$build/fuzz-seeds
rm -rf "$seeds"
"$build/fuzz/fuzz_make_seeds" "$seeds"
mkdir -p "$build/fuzz-findings"

# A UBSan report is an abort (the build has -fno-sanitize-recover), which libFuzzer records as
# a crash; leaks found at the end of an input are findings too.
export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:detect_leaks=1:allocator_may_return_null=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
# fuzz_metric scores every input on Vulkan too: lavapipe, with the validation layer on (the
# target fails on any message) but without its synchronization validation, which leaks inside
# the layer (as tools/sanitize.sh).
export VK_DRIVER_FILES=${VK_DRIVER_FILES:-/usr/share/vulkan/icd.d/lvp_icd.x86_64.json}
export MESA_SHADER_CACHE_DISABLE=true
export LIDARQ_SYNC_VALIDATION=0
# lavapipe's pipeline state looks leaked to libFuzzer's per-input leak check (fuzz_lsan.supp).
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tools/sanitizers/fuzz_lsan.supp:print_suppressions=0}

failed=()
for t in "${targets[@]}"; do
  corpus=$build/fuzz-corpus/$t
  mkdir -p "$corpus"
  dict=()
  [ -f "$root/fuzz/$t.dict" ] && dict=(-dict="$root/fuzz/$t.dict")
  log=$build/fuzz-findings/$t.log
  echo "== fuzz_$t: ${seconds}s"
  # -timeout: one input taking 10 s is a hang; -rss_limit_mb: one needing 2 GB is a finding.
  if "$build/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -max_len=32768 -print_final_stats=1 "${dict[@]}" \
      -artifact_prefix="$build/fuzz-findings/$t-" "$corpus" "$seeds/$t" >"$log" 2>&1; then
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 || true)
    echo "   ok: ${execs:-?} executions, ${cov:-cov: ?}, corpus $(ls "$corpus" | wc -l) inputs"
  else
    echo "   FINDING (log: $log):"
    grep -E 'ERROR|SUMMARY|runtime error|Test unit written|deadly signal|leak' "$log" | head -20 || true
    failed+=("$t")
  fi
done

if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz.sh: findings in: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz.sh: no findings in ${targets[*]}"
