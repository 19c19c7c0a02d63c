#!/usr/bin/env bash
# The whole command, timed: `lidarq scan` over 200 KITTI frames (the six kitti_hdl64 files
# linked 200 times into a temp dir, so the reads hit the page cache as a sequence would) with
# each backend; wall and CPU (user + sys) time from /usr/bin/time, and the load average beside
# them, since a loaded machine inflates the wall clock.
#
#   bench/scan_e2e.sh [BUILD_DIR] [FRAMES]      (defaults: build, 1000)
# Rows: cpu with one reader thread (--readers 1), cpu and vulkan with the default (one per core).
set -euo pipefail
build=${1:-build}
frames=${2:-1000}
here=$(cd "$(dirname "$0")" && pwd)
data=${LIDARQ_DATA_DIR:-$here/../../shared/data}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
for ((i = 0; i < frames; i++)); do
  ln -s "$(realpath "$data/kitti_hdl64/$(printf %06d $((i % 6))).bin")" "$dir/$(printf %06d "$i").bin"
done
export VK_DRIVER_FILES=${VK_DRIVER_FILES:-/usr/share/vulkan/icd.d/lvp_icd.x86_64.json}
echo "| backend | readers | wall s | user+sys CPU s | frames/s (wall) | CPU ms/frame | load (1 min) |"
echo "|---|---:|---:|---:|---:|---:|---:|"
for run in "cpu 1" "cpu 0" "vulkan 0"; do
  read -r backend readers <<<"$run"
  # One untimed run first: the page cache and lavapipe's shader cache warm, as a long scan's are.
  "$build/lidarq" scan "$dir" --sensor hdl64 --backend "$backend" --readers "$readers" \
    --output "$dir/out.jsonl" --force >/dev/null 2>&1
  /usr/bin/time -f '%e %U %S' -o "$dir/time" "$build/lidarq" scan "$dir" --sensor hdl64 \
    --backend "$backend" --readers "$readers" --output "$dir/out.jsonl" --force >/dev/null 2>&1
  read -r wall user sys <"$dir/time"
  load=$(cut -d' ' -f1 /proc/loadavg)
  label=$readers
  [ "$readers" = 0 ] && label="$(nproc) (default)"
  awk -v b="$backend" -v r="$label" -v w="$wall" -v u="$user" -v s="$sys" -v n="$frames" -v l="$load" \
    'BEGIN { printf "| %s | %s | %.2f | %.2f | %.0f | %.2f | %s |\n", b, r, w, u + s, n / w, 1000 * (u + s) / n, l }'
done
