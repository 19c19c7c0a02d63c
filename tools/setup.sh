#!/usr/bin/env bash
# Installs the Debian packages lidarq needs (only when one is missing), then configures and
# builds it into ./build (or $LIDARQ_BUILD_DIR). Safe to run again; later runs only rebuild.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  glslang-tools spirv-tools
  libeigen3-dev libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libfmt-dev liblzf-dev libpng-dev libtomlplusplus-dev
  clang libclang-rt-14-dev   # libFuzzer targets (tools/fuzz.sh)
  libpcap0.8-dev             # Velodyne and Ouster packet captures
  libbz2-dev liblz4-dev libzstd-dev libsqlite3-dev  # ROS bag chunks, MCAP, rosbag2 SQLite
  python3-rosbag             # the tests write ROS 1 bags with ROS's own writer
  pybind11-dev python3-pybind11 python3-numpy python3-pytest  # the Python module and its tests
  python3-dask python3-distributed python3-tqdm python3-pandas  # the fleet job
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}" >&2
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

build="${LIDARQ_BUILD_DIR:-build}"
launcher=""
command -v ccache >/dev/null && launcher="-DCMAKE_CXX_COMPILER_LAUNCHER=ccache"  # optional speed-up
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release $launcher ${LIDARQ_CMAKE_ARGS:-} >/dev/null
cmake --build "$build" -j"$(nproc)"
