#!/usr/bin/env bash
# The whole command, timed: `lidarq scan` over 200 KITTI frames (the six kitti_hdl64 files
# linked 200 times into a temp dir, so the reads hit the page cache as a sequence would) with
# each backend; wall and CPU (user + sys) time from /usr/bin/time, and the load average beside
# them, since a loaded machine inflates the wall clock.
#
#   bench/scan_e2e.sh [BUILD_DIR] [FRAMES]      (defaults: build, 200)
set -euo pipefail
build=${1:-build}
frames=${2:-200}
here=$(cd "$(dirname "$0")" && pwd)
data=${LIDARQ_DATA_DIR:-$here/../../shared/data}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
for ((i = 0; i < frames; i++)); do
  ln -s "$(realpath "$data/kitti_hdl64/$(printf %06d $((i % 6))).bin")" "$dir/$(printf %06d "$i").bin"
done
export VK_DRIVER_FILES=${VK_DRIVER_FILES:-/usr/share/vulkan/icd.d/lvp_icd.x86_64.json}
echo "| backend | wall s | user+sys CPU s | frames/s (wall) | CPU ms/frame | load (1 min) |"
echo "|---|---:|---:|---:|---:|---:|"
for backend in cpu vulkan; do
  # One untimed run first: the page cache and lavapipe's shader cache warm, as a long scan's are.
  "$build/lidarq" scan "$dir" --sensor hdl64 --backend "$backend" --output "$dir/out.jsonl" \
    --force >/dev/null 2>&1
  /usr/bin/time -f '%e %U %S' -o "$dir/time" "$build/lidarq" scan "$dir" --sensor hdl64 \
    --backend "$backend" --output "$dir/out.jsonl" --force >/dev/null 2>&1
  read -r wall user sys <"$dir/time"
  load=$(cut -d' ' -f1 /proc/loadavg)
  awk -v b="$backend" -v w="$wall" -v u="$user" -v s="$sys" -v n="$frames" -v l="$load" \
    'BEGIN { printf "| %s | %.2f | %.2f | %.0f | %.2f | %s |\n", b, w, u + s, n / w, 1000 * (u + s) / n, l }'
done
