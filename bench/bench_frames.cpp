#include "bench_frames.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>

#include <fmt/format.h>

#include "data_dir.hpp"
#include "lidarq/frame_setup.hpp"
#include "lidarq/io.hpp"
#include "lidarq/projection.hpp"
#include "ouster_frames.hpp"

namespace lidarq::bench {
namespace {

constexpr const char* kSources[] = {
    "kitti_hdl64/000000.bin", "kitti_hdl64/000001.bin", "kitti_hdl64/000002.bin",
    "kitti_hdl64/000003.bin", "kitti_hdl64/000004.bin", "kitti_hdl64/000005.bin",
    "wads_snow_sample/sample.bin",
};

// Every source goes through one geometry (the default setup's +3 / -25 degrees, as uniform
// rows at the sensor's grid size: `--rows R --cols C`), so a batch is one geometry and the cpu
// scorer batches its GEMMs; WADS loses its points above +3 degrees. The cells are the
// benchmark's own (a sweep), so frames are projected here rather than by frame_image.
ImageGeometry geometry_of(const Sensor& s) {
  SetupRequest request;
  request.flags.rows = s.rows;
  request.flags.cols = s.cols;
  auto setup = make_frame_setup(request);
  return setup ? setup->geometry : ImageGeometry{};
}

// A street-like frame: ground rings below the horizon, walls and objects above, about 10% of
// pixels without a return in speckles and 15% in sky rows, as in the KITTI projections.
RangeImage synthetic_frame(const Sensor& s, uint32_t seed) {
  RangeImage im = RangeImage::empty(geometry_of(s));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int sky = s.rows * 15 / 100;
  for (int u = sky; u < s.rows; ++u)
    for (int v = 0; v < s.cols; ++v) {
      if (unit(rng) < 0.1) continue;
      const double el = im.geometry.row_angle(u) * M_PI / 180.0;
      const double az = im.geometry.col_angle(v) * M_PI / 180.0;
      const double ground = el < -0.02 ? 1.73 / std::sin(-el) : 80.0;
      const double wall = 8.0 + 6.0 * std::abs(std::sin(3.0 * az + seed));
      const std::size_t px = static_cast<std::size_t>(u) * s.cols + v;
      im.range[px] = static_cast<float>(std::min({ground, wall, 80.0}) + 0.02 * unit(rng));
      im.intensity[px] = static_cast<float>(unit(rng));
    }
  return im;
}

}  // namespace

const std::vector<Sensor>& sensors() {
  static const std::vector<Sensor> list = {
      {"vlp16", 16, 1800}, {"hdl32", 32, 2048}, {"hdl64", 64, 2048}, {"os128", 128, 1024}};
  return list;
}

FramePool load_frames(const Sensor& sensor, int max_batch) {
  FramePool pool;
  std::vector<RangeImage> frames;
  // os128 is the real 128-beam frames: the Ouster captures' native 128 x 1024 images (nearly
  // full), each given the suite's one os128 geometry so that a batch is one geometry; only
  // the weights' angles differ from the capture's own.
  if (sensor.name == "os128") {
    for (OusterFrame& f : ouster128_frames(data_dir())) {
      if (f.image.rows() != sensor.rows || f.image.cols() != sensor.cols) continue;
      f.image.geometry = geometry_of(sensor);
      frames.push_back(std::move(f.image));
    }
    pool.source = fmt::format("ouster os0/os1/os2-128 captures, {} frames", frames.size());
  } else {
    for (const char* source : kSources) {
      const std::string path = data_dir() + "/" + source;
      if (!std::filesystem::exists(path)) continue;
      auto cloud = read_bin(path, BinFields::xyzi);
      if (!cloud) continue;
      auto image = project(*cloud, geometry_of(sensor));
      if (image) frames.push_back(std::move(image).value());
    }
    pool.source = "kitti+wads";
  }
  if (frames.empty()) {
    pool.source = "synthetic";
    for (uint32_t seed = 1; seed <= 7; ++seed) frames.push_back(synthetic_frame(sensor, seed));
  }
  pool.distinct = static_cast<int>(frames.size());
  for (int i = 0; i < pool.distinct + max_batch; ++i)
    pool.ring.push_back(frames[static_cast<std::size_t>(i % pool.distinct)]);
  return pool;
}

}  // namespace lidarq::bench
