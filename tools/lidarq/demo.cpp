// `lidarq demo`: the README's main job on a built-in default. Scores the real frames of the data
// folder (clear, snow, fog) and prints a table; without the folder it scores synthetic scenes
// made here, so the command always shows something.

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <numbers>
#include <random>
#include <variant>

#include <fmt/format.h>

#include "commands.hpp"
#include "lidarq/io.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/frame_setup.hpp"

namespace fs = std::filesystem;

namespace lidarq::cli {

namespace {

struct DemoOptions {
  BackendOptions backend;
  std::string data;
};

// A frame to score: a file of the data folder, or a synthetic cloud.
struct DemoFrame {
  std::string name;
  std::string condition;
  FrameSetup setup;  // the sensor's preset
  std::string path;   // empty for a synthetic frame
  PointCloud cloud;   // the synthetic frame's points
};

std::string data_dir(const DemoOptions& o) {
  if (!o.data.empty()) return o.data;
  const char* env = std::getenv("LIDARQ_DATA_DIR");
  return env && *env ? env : LIDARQ_DATA_DIR;
}

// The files of `folder` with `extension`, sorted, at most `limit`.
std::vector<fs::path> files_in(const fs::path& folder, const std::string& extension,
                               std::size_t limit) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec))
    if (e.is_regular_file() && e.path().string().ends_with(extension)) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  if (out.size() > limit) out.resize(limit);
  return out;
}

// The frames of the data folder, each with its sensor's preset geometry and cell.
Result<std::vector<DemoFrame>> real_frames(const fs::path& dir) {
  struct Source {
    const char* folder;
    const char* extension;
    std::size_t limit;
    const char* condition;
    const char* sensor;
  };
  const Source sources[] = {
      {"kitti_hdl64", ".bin", 6, "clear", "hdl64"},
      {"nuscenes_hdl32", ".pcd.bin", 1, "clear", "hdl32"},
      {"wads_snow_sample", ".bin", 1, "heavy snow", "wads"},
      {"radiate_fog_hdl32/velo_lidar", ".csv", 3, "fog", "hdl32"},
  };
  std::vector<DemoFrame> frames;
  for (const auto& s : sources) {
    SetupRequest request;
    request.flags.sensor = s.sensor;
    auto setup = make_frame_setup(request);
    if (!setup) return setup.error();
    for (const auto& p : files_in(dir / s.folder, s.extension, s.limit))
      frames.push_back({fs::relative(p, dir).string(), std::string(s.condition) + " (" + s.sensor + ")",
                        *setup, p.string(), {}});
  }
  return frames;
}

// A street-like scene seen from 1.73 m up: ground, two boxes and a far wall, one point per
// pixel centre of the KITTI grid. `noise` of the rays instead return from a scatterer between
// 1 and 8 m (falling snow); `fog_range` > 0 loses every return beyond it.
PointCloud synthetic_scene(const ImageGeometry& g, double noise, double fog_range,
                           uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  constexpr double kHeight = 1.73, kDeg = std::numbers::pi / 180;
  PointCloud cloud;
  for (int u = 0; u < g.rows; ++u) {
    const double el = g.row_angle(u) * kDeg;
    for (int v = 0; v < g.cols; ++v) {
      const double az_deg = g.col_angle(v);
      const double az = az_deg * kDeg;
      // Horizontal distance to what the ray meets: wall at 40 m, boxes at 8 and 12 m.
      double horizontal = 40.0;
      float intensity = 0.2f;
      const double box = az_deg > 20 && az_deg < 40 ? 8.0 : az_deg > -100 && az_deg < -70 ? 12.0 : 0;
      if (box > 0 && box * std::tan(el) < 0.5) {
        horizontal = box;
        intensity = 0.6f;
      }
      if (el < 0 && kHeight / std::tan(-el) < horizontal) {
        horizontal = kHeight / std::tan(-el);
        intensity = 0.4f;
      }
      double range = horizontal / std::cos(el);
      if (unit(rng) < noise) {
        range = 1.0 + 7.0 * unit(rng);
        intensity = 0.02f;
      }
      if (range > 80.0 || (fog_range > 0 && range > fog_range)) continue;
      cloud.push_back(static_cast<float>(range * std::cos(el) * std::cos(az)),
                      static_cast<float>(range * std::cos(el) * std::sin(az)),
                      static_cast<float>(range * std::sin(el)), intensity);
    }
  }
  return cloud;
}

// On `lidarq score`'s default setup (the hdl64 preset).
std::vector<DemoFrame> synthetic_frames() {
  const FrameSetup& d = default_frame_setup();
  const ImageGeometry& g = d.geometry;
  return {
      {"synthetic street", "clear", d, "", synthetic_scene(g, 0.0, 0.0, 1)},
      {"synthetic street", "snow (25% scatter)", d, "", synthetic_scene(g, 0.25, 0.0, 2)},
      {"synthetic street", "fog (20 m, 10% scatter)", d, "", synthetic_scene(g, 0.10, 20.0, 3)},
  };
}

// The name cut in the middle to fit the table's first column.
std::string fit(const std::string& name, std::size_t width) {
  if (name.size() <= width) return name;
  const std::size_t head = (width - 3) / 2;
  return name.substr(0, head) + "..." + name.substr(name.size() - (width - 3 - head));
}

Result<FrameScore> score_frame(DemoFrame& f, Scorer& scorer) {
  auto frame = f.path.empty() ? frame_image(f.cloud, f.setup) : load_frame(f.path, f.setup);
  if (!frame) return f.path.empty() ? frame.error().with_context(f.name) : frame.error();
  return scorer.score(frame->image, f.setup.metric);
}

int run_demo(const DemoOptions& o) {
  const fs::path dir = fs::path(data_dir(o)).lexically_normal();
  const bool real = fs::is_directory(dir);
  auto listed = real ? real_frames(dir) : Result<std::vector<DemoFrame>>(synthetic_frames());
  if (!listed) {
    std::cerr << "lidarq: " << listed.error().message << '\n';
    return static_cast<int>(kExitFailed);
  }
  std::vector<DemoFrame> frames = std::move(listed).value();

  return run_with_scorer(o.backend, [&](Scorer& scorer) {
    if (real)
      fmt::print("Real frames from {}\n", dir.string());
    else
      fmt::print("No data folder at {} (set LIDARQ_DATA_DIR): synthetic frames instead\n",
                 dir.string());
    fmt::print("backend {} on {}; inverse-square weights, intensity multiplier off\n\n",
               to_string(scorer.backend()), scorer.device());
    fmt::print("{:<44} {:<24} {:>8} {:>6} {:>15}\n", "frame", "condition (sensor)", "score",
               "cell", "cells occupied");
    int failed = 0;
    for (auto& f : frames) {
      auto s = score_frame(f, scorer);
      if (!s) {
        ++failed;
        std::cerr << "lidarq: " << s.error().message << '\n';
        fmt::print("{:<44} {:<24} {:>8}\n", fit(f.name, 44), f.condition, "error");
        continue;
      }
      std::string score = s->score ? fmt::format("{:.4f}", *s->score) : "-";
      fmt::print("{:<44} {:<24} {:>8} {:>6} {:>15}\n", fit(f.name, 44), f.condition, score,
                 fmt::format("{}x{}", f.setup.metric.cell_rows, f.setup.metric.cell_cols),
                 fmt::format("{}/{}", s->cells_occupied, s->grid.cells()));
    }
    fmt::print("\nThe score is the mean over cells of Moran's I of the ranges; lower is more anomalous\n"
               "(scattered returns of snow, fog, spray). A cell on a smooth surface scores near 1,\n"
               "but a whole clear frame sits about 0.45-0.7, by sensor and setup, and without the\n"
               "intensity multiplier fog can score like clear weather. For verdicts, calibrate\n"
               "each sensor on its own clear frames and score with the config it writes:\n"
               "  lidarq calibrate --sensor S --out S.toml CLEAR...   then   lidarq score --config S.toml FRAME...\n"
               "(README, \"Score ranges and thresholds\").\n");
    return static_cast<int>(failed > 0 ? kExitFailed : kExitOk);
  });
}

}  // namespace

Command add_demo_command(CLI::App& parent) {
  auto o = std::make_shared<DemoOptions>();
  CLI::App* app =
      parent.add_subcommand("demo", "Score the bundled real frames (clear, snow, fog) in a table");
  add_backend_options(*app, o->backend);
  app->add_option("--data", o->data,
                  "Folder of real frames (default: $LIDARQ_DATA_DIR, else the build's)");
  return {app, [o] { return run_demo(*o); }};
}

}  // namespace lidarq::cli
