#!/usr/bin/env bash
# The README's test command: set up (install, build), then run the whole suite on lavapipe
# with the Vulkan validation layers on (ctest sets the environment of each test).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
build="${LIDARQ_BUILD_DIR:-build}"
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" --timeout 600
# Say why the real-data tests were skipped, rather than leave a bare "did not run" list.
data="${LIDARQ_DATA_DIR:-../shared/data}"
if [ ! -d "$data" ]; then
  echo "test.sh: no real LiDAR frames at $data: the tests that need them were skipped" \
       "(put ../shared/data beside the repository or set LIDARQ_DATA_DIR)"
fi
