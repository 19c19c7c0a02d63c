#!/usr/bin/env bash
# The whole command, timed: `lidarq scan` over 200 KITTI frames (the six kitti_hdl64 files
# linked 200 times into a temp dir, so the reads hit the page cache as a sequence would) with
# each backend; wall and CPU (user + sys) time from /usr/bin/time, and the load average beside
# them, since a loaded machine inflates the wall clock.
#
#   bench/scan_e2e.sh [BUILD_DIR] [FRAMES]      (defaults: build, 1000)
# Rows: cpu with every frame read on the scorer's thread (--queue 0), with a reader thread per
# core (--readers = nproc: round 4's default), and cpu and vulkan with the default (a reader
# thread per core less one, the scorer's thread reading with them while it waits);
# then a ROS 1 bag (lz4) of 100 of the frames (bench/make_kitti_bag.py, python3-rosbag), read
# on the scorer's thread (--queue 0) and on a thread of its own (the default).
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
for run in "cpu 0 0" "cpu $(nproc) 8" "cpu 0 8" "vulkan 0 8"; do
  read -r backend readers queue <<<"$run"
  # One untimed run first: the page cache and lavapipe's shader cache warm, as a long scan's are.
  "$build/lidarq" scan "$dir" --sensor hdl64 --backend "$backend" --readers "$readers" \
    --queue "$queue" --output "$dir/out.jsonl" --force >/dev/null 2>&1
  /usr/bin/time -f '%e %U %S' -o "$dir/time" "$build/lidarq" scan "$dir" --sensor hdl64 \
    --backend "$backend" --readers "$readers" --queue "$queue" --output "$dir/out.jsonl" \
    --force >/dev/null 2>&1
  read -r wall user sys <"$dir/time"
  load=$(cut -d' ' -f1 /proc/loadavg)
  label="$readers"
  [ "$readers" = 0 ] && label="$(($(nproc) > 1 ? $(nproc) - 1 : 1)) + the scorer's (default)"
  [ "$queue" = 0 ] && label="none: the scorer's thread (--queue 0)"
  awk -v b="$backend" -v r="$label" -v w="$wall" -v u="$user" -v s="$sys" -v n="$frames" -v l="$load" \
    'BEGIN { printf "| %s | %s | %.2f | %.2f | %.0f | %.2f | %s |\n", b, r, w, u + s, n / w, 1000 * (u + s) / n, l }'
done

[ -x /usr/bin/python3 ] && /usr/bin/python3 -c 'import rosbag' 2>/dev/null || exit 0
/usr/bin/python3 "$here/make_kitti_bag.py" "$data" "$dir/run.bag" 100 lz4
echo
echo "| input | --queue | wall s | user+sys CPU s | frames/s (wall) | CPU ms/frame | load (1 min) |"
echo "|---|---:|---:|---:|---:|---:|---:|"
for queue in 0 3; do
  "$build/lidarq" scan "$dir/run.bag" --sensor hdl64 --backend cpu --queue "$queue" \
    --output "$dir/out.jsonl" --force >/dev/null 2>&1
  /usr/bin/time -f '%e %U %S' -o "$dir/time" "$build/lidarq" scan "$dir/run.bag" --sensor hdl64 \
    --backend cpu --queue "$queue" --output "$dir/out.jsonl" --force >/dev/null 2>&1
  read -r wall user sys <"$dir/time"
  load=$(cut -d' ' -f1 /proc/loadavg)
  awk -v q="$queue" -v w="$wall" -v u="$user" -v s="$sys" -v l="$load" \
    'BEGIN { printf "| ROS 1 bag, lz4, 100 frames, cpu | %s | %.2f | %.2f | %.0f | %.2f | %s |\n", q, w, u + s, 100 / w, 10 * (u + s), l }'
done
