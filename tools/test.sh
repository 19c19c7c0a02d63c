#!/usr/bin/env bash
# The README's test command: set up (install, build), then run the whole suite on lavapipe
# with the Vulkan validation layers on (ctest sets the environment of each test).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
build="${LIDARQ_BUILD_DIR:-build}"
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" --timeout 600
