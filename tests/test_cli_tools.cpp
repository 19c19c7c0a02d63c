// The users' tools as a user runs them: `lidarq render` on the real snow frame (picture size,
// red outlines exactly on the low-I cells of `score --cells`, and those cells are the snowy
// ones by the per-point labels), `calibrate` on the KITTI frames, `devices` and `validate` on
// lavapipe; lidarq-bench-plot on a hand-written benchmark JSON.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <variant>

#include "lidarq/io.hpp"
#include "lidarq/labels.hpp"
#include "lidarq/plot.hpp"
#include "lidarq/projection.hpp"
#include "lidarq/sensors.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

using nlohmann::json;
using test::data_path;
using test::run_cli;

std::string q(const std::string& s) { return "'" + s + "'"; }
std::string scratch(const std::string& name) { return test::temp_dir() + "/" + name; }

const std::string kSnow = "wads_snow_sample/sample.bin";
constexpr int kHeader = 52;  // render's header band (its --help says so)
constexpr int kFooter = 48;  // its footer (azimuth ticks, colour bar)
constexpr int kMargin = 56;  // its right margin (elevation ticks)
constexpr double kThreshold = 0.2;

std::string kitti_frames() {
  std::string s;
  for (int i = 0; i < 6; ++i) s += q(data_path("kitti_hdl64/00000" + std::to_string(i) + ".bin")) + " ";
  return s;
}

TEST(Render, SnowFrameOutlinesExactlyTheLowMoranCellsAndTheyAreSnowy) {
  LIDARQ_REQUIRE_DATA();
  const std::string png = scratch("snow.png");
  const int scale = 3;
  auto r = run_cli("render " + q(data_path(kSnow)) + " --sensor wads --out " + q(png) +
                   " --scale " + std::to_string(scale) + " --threshold " + std::to_string(kThreshold));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The outlines judge the term the score averages (I, K-weighted with --gamma-ref), not I.
  EXPECT_NE(r.out.find("occupied cells with term < "), std::string::npos) << r.out;
  auto cells = run_cli("score --cells --sensor wads " + q(data_path(kSnow)));
  ASSERT_EQ(cells.exit_code, 0) << cells.err;
  const json rec = json::parse(cells.out);
  const int V = rec["grid"]["rows"], H = rec["grid"]["cols"];
  const int a = rec["grid"]["cell_rows"], b = rec["grid"]["cell_cols"];
  auto preset = sensor_preset("wads");
  ASSERT_TRUE(preset.ok());
  const ImageGeometry geometry = preset->geometry;
  ASSERT_EQ(V * a, geometry.rows);
  ASSERT_EQ(H * b, geometry.cols);

  auto im = plot::read_png(png);
  ASSERT_TRUE(im.ok()) << im.error().message;
  EXPECT_EQ(im->width, geometry.cols + kMargin);
  EXPECT_EQ(im->height, kHeader + geometry.rows * scale + kFooter);
  // A cell is outlined when the middle of its left edge (inside its own bounds, 1 px in from
  // the grid line) is pure red; viridis never gives (255, 0, 0).
  auto red = [&](int x, int y) {
    const plot::Rgb c = im->at(x, y);
    return c.r == 255 && c.g == 0 && c.b == 0;
  };
  int outlined = 0, low = 0, disagree = 0;
  std::vector<bool> is_outlined(static_cast<std::size_t>(V * H));
  for (int cr = 0; cr < V; ++cr)
    for (int cc = 0; cc < H; ++cc) {
      const std::size_t i = static_cast<std::size_t>(cr * H + cc);
      const bool o = red(cc * b + 1, kHeader + cr * a * scale + a * scale / 2);
      const json& m = rec["cells"]["moran"][i];
      const bool l = !m.is_null() && m.get<double>() < kThreshold;
      is_outlined[i] = o;
      outlined += o;
      low += l;
      disagree += o != l;
    }
  EXPECT_GT(low, 0);
  EXPECT_EQ(outlined, low);
  EXPECT_EQ(disagree, 0);
  EXPECT_NE(r.out.find(std::to_string(low) + " of "), std::string::npos) << r.out;

  // Falling snow by the labels (110): a pixel is snow when the frame's nearest return there is
  // a falling-snow point. Accumulated snow (111) lies on the ground as a smooth surface, which
  // is spatially autocorrelated like any road: it is not interference and scores high I
  // (measured: 2% of pixels in cells with I < 0.1, 31% at I 0.3-0.4), so it is left out.
  auto frame = read_frame(data_path(kSnow));
  ASSERT_TRUE(frame.ok());
  PointCloud cloud = std::get<PointCloud>(std::move(frame).value());
  ASSERT_TRUE(attach_labels(cloud, data_path("wads_snow_sample/sample.label")).ok());
  PointCloud snow;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (cloud.label[i] == 110)
      snow.push_back(cloud.x[i], cloud.y[i], cloud.z[i], cloud.intensity[i]);
  auto all_im = project(cloud, geometry);
  auto snow_im = project(snow, geometry);
  ASSERT_TRUE(all_im.ok() && snow_im.ok());
  std::vector<int> px(static_cast<std::size_t>(V * H)), snow_px(px.size());
  for (int u = 0; u < geometry.rows; ++u)
    for (int v = 0; v < geometry.cols; ++v) {
      if (all_im->range_at(u, v) <= 0) continue;
      const std::size_t c = static_cast<std::size_t>((u / a) * H + v / b);
      ++px[c];
      snow_px[c] += snow_im->range_at(u, v) == all_im->range_at(u, v);
    }
  double in_sum = 0, out_sum = 0;
  int in_n = 0, out_n = 0;
  for (std::size_t c = 0; c < px.size(); ++c) {
    if (px[c] == 0) continue;
    const double f = static_cast<double>(snow_px[c]) / px[c];
    if (is_outlined[c]) in_sum += f, ++in_n;
    else out_sum += f, ++out_n;
  }
  ASSERT_GT(in_n, 0);
  ASSERT_GT(out_n, 0);
  const double in_frac = in_sum / in_n, out_frac = out_sum / out_n;
  // Measured: 0.275 in the 81 outlined cells, 0.091 in the 142 others.
  std::cout << "falling-snow fraction: outlined cells " << in_frac << " (" << in_n << "), others "
            << out_frac << " (" << out_n << ")\n";
  EXPECT_GT(in_frac, 2 * out_frac);
}

TEST(Render, IntensityColouringAndBadInputs) {
  LIDARQ_REQUIRE_DATA();
  const std::string png = scratch("kitti_intensity.png");
  auto r = run_cli("render " + q(data_path("kitti_hdl64/000000.bin")) +
                   " --sensor hdl64 --color intensity --backend reference --out " + q(png));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto im = plot::read_png(png);
  ASSERT_TRUE(im.ok());
  EXPECT_EQ(im->height, kHeader + 64 * 4 + kFooter);
  // No-return pixels are black: the HDL-64E leaves some pixels empty.
  int black = 0;
  for (int y = kHeader; y < im->height; ++y)
    for (int x = 0; x < im->width; ++x) {
      const plot::Rgb c = im->at(x, y);
      black += c.r == 0 && c.g == 0 && c.b == 0;
    }
  EXPECT_GT(black, 0);
  auto bad = run_cli("render " + q(scratch("missing.bin")) + " --out " + q(scratch("x.png")));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("missing.bin"), std::string::npos) << bad.err;
  const std::string unwritable = scratch("no-dir/x.png");
  auto nodir = run_cli("render " + q(data_path("kitti_hdl64/000000.bin")) +
                       " --backend reference --out " + q(unwritable));
  EXPECT_EQ(nodir.exit_code, 1);
  EXPECT_NE(nodir.err.find(unwritable), std::string::npos) << nodir.err;
  EXPECT_EQ(run_cli("render x.bin --out y.png --scale 0").exit_code, 2);
}

TEST(Calibrate, KittiGivesAGammaRefInsideTheDataAndAConfigScoreAccepts) {
  LIDARQ_REQUIRE_DATA();
  const std::string toml = scratch("calib.toml");
  auto r = run_cli("calibrate --sensor hdl64 --fpr none --json --out " + q(toml) + " " + kitti_frames());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_EQ(j["frames"].size(), 6u);
  const double gamma = j["gamma_ref"];
  const json& cells = j["cell_mean_intensity"];
  EXPECT_GE(gamma, cells["p25"].get<double>());
  EXPECT_LE(gamma, cells["p75"].get<double>());
  EXPECT_DOUBLE_EQ(gamma, cells["median"].get<double>());
  EXPECT_GT(gamma, 0.0);
  EXPECT_LT(gamma, 0.99);  // KITTI reflectance lies in [0, 0.99]
  const json& frames = j["frame_mean_intensity"];
  EXPECT_LE(frames["min"].get<double>(), frames["median"].get<double>());
  EXPECT_LE(frames["p5"].get<double>(), frames["p95"].get<double>());

  const std::string frame = q(data_path("kitti_hdl64/000000.bin"));
  auto plain = run_cli("score --backend reference --sensor hdl64 " + frame);
  auto configured = run_cli("score --backend reference --config " + q(toml) + " " + frame);
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  ASSERT_EQ(configured.exit_code, 0) << configured.err;
  const json a = json::parse(plain.out), b = json::parse(configured.out);
  EXPECT_EQ(a["intensity_multiplier"], "off");
  ASSERT_TRUE(b["intensity_multiplier"].is_object()) << configured.out;
  EXPECT_NEAR(b["intensity_multiplier"]["gamma_ref"].get<double>(), gamma, 1e-5);
  EXPECT_EQ(a["grid"], b["grid"]);  // the preset's cell, carried into the config
  EXPECT_NE(a["score"], b["score"]);

  const std::string jsonc = scratch("calib.json");
  ASSERT_EQ(run_cli("calibrate --sensor hdl64 --fpr none --out " + q(jsonc) + " " + kitti_frames()).exit_code, 0);
  auto cfg = run_cli("score --backend reference --config " + q(jsonc) + " " + frame);
  ASSERT_EQ(cfg.exit_code, 0) << cfg.err;
  EXPECT_TRUE(json::parse(cfg.out)["intensity_multiplier"].is_object());
  EXPECT_EQ(run_cli("calibrate --fpr none --out " + q(scratch("c.ini")) + " " + frame).exit_code, 1);
}

TEST(Devices, LavapipeIsListedAndPicked) {
  auto r = run_cli("devices");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("llvmpipe"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("<- picked"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("picked: [0] llvmpipe"), std::string::npos) << r.out;
  auto j = run_cli("devices --json --device llvmpipe");
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const json d = json::parse(j.out);
  EXPECT_EQ(d["picked"], 0);
  EXPECT_EQ(d["selector"], "llvmpipe");
  ASSERT_GE(d["devices"].size(), 1u);
  const json& dev = d["devices"][0];
  for (const char* key : {"name", "type", "driver_name", "driver_info", "api_version", "subgroup_size",
                          "subgroup_arithmetic", "max_shared_memory", "max_workgroup_invocations",
                          "max_workgroup_size", "max_storage_buffer_range",
                          "max_texel_buffer_elements", "float_texel_buffers", "shader_float64",
                          "timestamps", "timestamp_period_ns", "picked", "reason"})
    EXPECT_TRUE(dev.contains(key)) << key;
  EXPECT_EQ(dev["driver_name"], "llvmpipe");
  EXPECT_EQ(dev["type"], "CPU");
  EXPECT_EQ(dev["picked"], true);
  EXPECT_GT(dev["subgroup_size"].get<int>(), 0);
  EXPECT_GT(dev["max_texel_buffer_elements"].get<int64_t>(), 65535) << "Vulkan's minimum limit";
  EXPECT_EQ(dev["float_texel_buffers"], true);
  EXPECT_NE(r.out.find("texel buffers"), std::string::npos) << r.out;
  auto none = run_cli("devices --device no-such-gpu");
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_NE(none.err.find("no-such-gpu"), std::string::npos) << none.err;
}

TEST(Devices, NoDriverIsAClearErrorAndExit1) {
  const char* old = std::getenv("VK_DRIVER_FILES");
  const std::string saved = old ? old : "";
  setenv("VK_DRIVER_FILES", "/nonexistent/icd.json", 1);
  auto r = run_cli("devices");
  if (old) setenv("VK_DRIVER_FILES", saved.c_str(), 1);
  else unsetenv("VK_DRIVER_FILES");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no Vulkan devices"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(Validate, RealFramePassesOnLavapipeAndAZeroToleranceFails) {
  LIDARQ_REQUIRE_DATA();
  const std::string frame = q(data_path("kitti_hdl64/000000.bin"));
  auto r = run_cli("validate --sensor hdl64 --gamma-ref 0.29 " + frame);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("PASS  "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("max|dI|"), std::string::npos);
  EXPECT_NE(r.out.find("PASS: 1 of 1 frames"), std::string::npos) << r.out;
  auto j = run_cli("validate --json --sensor hdl64 --gamma-ref 0.29 " + frame);
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const json v = json::parse(j.out);
  EXPECT_EQ(v["verdict"], "PASS");
  const json& f = v["frames"][0];
  // float32 on the device against double: close, but not identical on a real frame.
  const double dmoran = f["max_abs_moran"];
  EXPECT_GT(dmoran, 0.0);
  EXPECT_LE(dmoran, 1e-4);
  EXPECT_LE(f["abs_score"].get<double>(), 1e-5);
  EXPECT_EQ(f["mismatches"], 0);
  // The difference is not 0, so a zero tolerance must fail.
  auto strict = run_cli("validate --sensor hdl64 --gamma-ref 0.29 --tolerance-moran 0 " + frame);
  EXPECT_EQ(strict.exit_code, 1) << strict.out;
  EXPECT_NE(strict.out.find("FAIL: 0 of 1 frames"), std::string::npos) << strict.out;
  auto missing = run_cli("validate " + frame + " " + q(scratch("nope.bin")));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("nope.bin"), std::string::npos);
  EXPECT_NE(missing.out.find("1 could not be scored"), std::string::npos) << missing.out;
}

}  // namespace
}  // namespace lidarq

namespace lidarq {
namespace {

// lidarq-bench-plot reads --benchmark_out JSON: in-flight cases get rows of their own (not
// merged into batch 1), and a name it cannot parse is listed as another entry, not a crash.
TEST(BenchPlot, InFlightRowsAndMalformedNames) {
  const std::string in = test::fixture("bench.json");
  {
    std::ofstream f(in);
    f << R"({"context": {}, "benchmarks": [
      {"name": "score/vulkan:0/hdl64/8x64/inverse-square/batch:1/real_time", "run_type": "iteration",
       "real_time": 4.0, "time_unit": "ms", "frames/s": 250.0},
      {"name": "score/vulkan:0/hdl64/8x64/inverse-square/batch:1/in-flight:2/real_time",
       "run_type": "iteration", "real_time": 2.0, "time_unit": "ms", "frames/s": 500.0},
      {"name": "score/vulkan:0/hdl64/8x64/inverse-square/batch:zz/real_time", "run_type": "iteration",
       "real_time": 1.0, "time_unit": "ms"}]})";
  }
  const std::string table = test::fixture("bench.md");
  auto r = test::run_tool("lidarq-bench-plot", "'" + in + "' --table '" + table + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream t(table);
  const std::string md((std::istreambuf_iterator<char>(t)), {});
  EXPECT_NE(md.find("| hdl64/8x64/inverse-square/batch:1 | 4"), std::string::npos) << md;
  EXPECT_NE(md.find("| hdl64/8x64/inverse-square/batch:1/in-flight:2 | 2"), std::string::npos) << md;
  EXPECT_NE(md.find("batch:zz"), std::string::npos) << md;

  auto bad = test::run_tool("lidarq-bench-plot", "'" + test::fixture("missing.json") + "'");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("missing.json"), std::string::npos) << bad.err;
  const std::string typed = test::fixture("typed.json");
  std::ofstream(typed) << R"({"benchmarks": [{"name": 5}]})";
  auto wrong = test::run_tool("lidarq-bench-plot", "'" + typed + "'");
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_NE(wrong.err.find("typed.json"), std::string::npos) << wrong.err;
}

// With --benchmark_repetitions the table shows each case's median, not its last repetition.
TEST(BenchPlot, RepetitionsReportTheMedian) {
  const std::string in = test::fixture("reps.json");
  const std::string run = "score/cpu/hdl64/8x64/inverse-square/batch:1/real_time";
  std::ofstream(in) << R"({"benchmarks": [
    {"name": ")" << run << R"(", "run_name": ")" << run << R"(", "run_type": "iteration",
     "real_time": 1.0, "time_unit": "ms", "frames/s": 1000.0},
    {"name": ")" << run << R"(", "run_name": ")" << run << R"(", "run_type": "iteration",
     "real_time": 9.0, "time_unit": "ms", "frames/s": 111.0},
    {"name": ")" << run << R"(_median", "run_name": ")" << run << R"(", "run_type": "aggregate",
     "aggregate_name": "median", "real_time": 2.0, "time_unit": "ms", "frames/s": 500.0}]})";
  auto r = test::run_tool("lidarq-bench-plot", "'" + in + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| hdl64/8x64/inverse-square/batch:1 | 2 |"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace lidarq
