// `lidarq score` and `lidarq demo` as a user runs them: the JSON records, both backends on a real
// frame, and every bad input giving a one-line message naming the file and a non-zero exit.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "lidarq/io.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/ply.hpp"
#include "support/test_env.hpp"
#include "support/text_files.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::run_cli;

using test::fixture;

ImageGeometry grid(int rows, int cols) {
  ImageGeometry g;
  g.rows = rows;
  g.cols = cols;
  return g;
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

std::vector<json> records(const std::string& out) { return test::json_lines(out); }

int lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

// Points on a sphere of radius 10 m over the KITTI field of view, with some intensity pattern.
PointCloud sphere_cloud() {
  PointCloud c;
  constexpr double kDeg = std::numbers::pi / 180;
  for (double el = -24.5; el < 2.5; el += 0.4)
    for (double az = -179.5; az < 180; az += 0.5) {
      const double r = 10 + 0.5 * std::sin(az * kDeg * 7);
      c.push_back(static_cast<float>(r * std::cos(el * kDeg) * std::cos(az * kDeg)),
                  static_cast<float>(r * std::cos(el * kDeg) * std::sin(az * kDeg)),
                  static_cast<float>(r * std::sin(el * kDeg)), static_cast<float>(el + 30));
    }
  return c;
}

const std::string& good_bin() {
  static const std::string path = [] {
    std::string p = fixture("good.bin");
    EXPECT_TRUE(write_bin(p, sphere_cloud(), BinFields::xyzi).ok());
    return p;
  }();
  return path;
}

// Runs a command expected to fail, checking the message is one line naming `needle`.
void expect_failure(const std::string& args, int code, const std::string& needle) {
  SCOPED_TRACE(args);
  auto r = run_cli(args);
  EXPECT_EQ(r.exit_code, code) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_EQ(r.err.rfind("lidarq: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
}

TEST(CliScore, RealKittiFrameAgreesAcrossBackends) {
  LIDARQ_REQUIRE_DATA();
  const std::string path = test::data_path("kitti_hdl64/000000.bin");
  json by_backend[2];
  const char* backends[] = {"reference", "vulkan"};
  for (int b = 0; b < 2; ++b) {
    auto r = run_cli(std::string("score --cells --backend ") + backends[b] + " " + quoted(path));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto recs = records(r.out);
    ASSERT_EQ(recs.size(), 1u) << r.out;
    by_backend[b] = recs[0];
  }
  const json& ref = by_backend[0];
  const json& vk = by_backend[1];
  for (const json* j : {&ref, &vk}) {
    for (const char* key : {"source", "status", "score", "grid", "cells_occupied", "points_in",
                            "points_used", "points_dropped", "backend", "device",
                            "intensity_multiplier", "weights", "empty_cells", "setup",
                            "lidarq_version", "cells"})
      EXPECT_TRUE(j->contains(key)) << key << " missing in " << j->dump();
    EXPECT_EQ((*j)["source"], path);
    EXPECT_EQ((*j)["status"], "ok");
    // The default is the hdl64 preset, its 4 x 64 cell included.
    EXPECT_EQ((*j)["grid"], json({{"rows", 16}, {"cols", 32}, {"cell_rows", 4}, {"cell_cols", 64}}));
    EXPECT_EQ((*j)["setup"]["sensor"], "hdl64");
    EXPECT_EQ((*j)["points_in"], fs::file_size(path) / 16);
    EXPECT_EQ((*j)["points_used"].get<uint64_t>() + (*j)["points_dropped"]["out_of_fov"].get<uint64_t>() +
                  (*j)["points_dropped"]["invalid"].get<uint64_t>(),
              (*j)["points_in"].get<uint64_t>());
    EXPECT_EQ((*j)["intensity_multiplier"], "off");
    EXPECT_EQ((*j)["weights"], "inverse-square");
    EXPECT_EQ((*j)["empty_cells"], "skip");
    const json& cells = (*j)["cells"];
    for (const char* key : {"n", "moran", "multiplier", "mean_intensity"})
      ASSERT_EQ(cells[key].size(), 512u) << key;
    EXPECT_FALSE(cells.contains("k"));  // renamed: "k" is the multiplier's scale
    int occupied = 0;
    for (std::size_t c = 0; c < 512; ++c) {
      const bool empty = cells["n"][c] == 0;
      occupied += !empty;
      EXPECT_EQ(cells["moran"][c].is_null(), empty) << "cell " << c;
      EXPECT_EQ(cells["mean_intensity"][c].is_null(), empty) << "cell " << c;
    }
    EXPECT_EQ((*j)["cells_occupied"], occupied);
  }
  EXPECT_EQ(ref["backend"], "reference");
  EXPECT_EQ(vk["backend"], "vulkan");
  EXPECT_EQ(ref["points_used"], vk["points_used"]);
  EXPECT_EQ(ref["cells"]["n"], vk["cells"]["n"]);
  EXPECT_NEAR(ref["score"].get<double>(), vk["score"].get<double>(), 1e-5);
  for (std::size_t c = 0; c < 512; ++c) {
    if (ref["cells"]["moran"][c].is_null()) continue;
    EXPECT_NEAR(ref["cells"]["moran"][c].get<double>(), vk["cells"]["moran"][c].get<double>(), 1e-4)
        << "cell " << c;
  }
}

TEST(CliScore, TheOneDefaultIsTheHdl64Preset) {
  // Without --sensor the record is byte for byte the one of --sensor hdl64, and says so.
  const std::string file = quoted(good_bin());
  auto plain = run_cli("score --backend reference --cells " + file);
  auto named = run_cli("score --backend reference --cells --sensor hdl64 " + file);
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  ASSERT_EQ(named.exit_code, 0) << named.err;
  EXPECT_EQ(plain.out, named.out);
  const json j = records(plain.out).at(0);
  EXPECT_EQ(j["grid"]["cell_rows"], 4);
  EXPECT_EQ(j["grid"]["cell_cols"], 64);
  const json& setup = j["setup"];
  EXPECT_EQ(setup["sensor"], "hdl64");
  EXPECT_EQ(setup["beams"], "preset");
  EXPECT_EQ(setup["rows"], 64);
  EXPECT_EQ(setup["cols"], 2048);
  EXPECT_EQ(setup["fov_up"], 3.0);
  EXPECT_EQ(setup["fov_down"], -25.0);
  EXPECT_EQ(setup["az_min"], -180.0);
  EXPECT_EQ(setup["az_max"], 180.0);
  EXPECT_EQ(setup["cell"], "4x64");
  EXPECT_EQ(setup["weights"], "inverse-square");
  EXPECT_EQ(setup["intensity"], "directional");
  EXPECT_EQ(setup["gamma_ref"], nullptr);
  EXPECT_EQ(setup["k"], 1.0);
  EXPECT_EQ(setup["empty_cells"], "skip");
  EXPECT_EQ(setup["rows_from"], "elevation");
  EXPECT_EQ(setup["fields"], "auto");
  // The version is the one --version prints.
  auto version = run_cli("--version");
  EXPECT_EQ(version.out.find(j["lidarq_version"].get<std::string>()), 7u) << version.out;
  // Error records say the setup too.
  auto missing = run_cli("score --backend reference --gamma-ref 3 " + quoted(fixture("nope.bin")));
  EXPECT_EQ(missing.exit_code, 1);
  const json e = records(missing.out).at(0);
  EXPECT_EQ(e["status"], "error");
  EXPECT_EQ(e["setup"]["gamma_ref"], 3.0);
  EXPECT_EQ(e["backend_choice"]["requested"], "reference") << e.dump();  // and the backend
  // --help says what the default is.
  auto help = run_cli("score --help");
  EXPECT_NE(help.out.find("`lidarq score FILE` is `lidarq score --sensor hdl64 FILE`"),
            std::string::npos)
      << help.out;
}

TEST(CliScore, SyntheticFrameRecordAndOptions) {
  auto r = run_cli("score --backend reference --gamma-ref 20 --k 0.5 --weights uniform "
                   "--empty-cells zero --cell 16x128 " + quoted(good_bin()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(test::without_input_warnings(r.err), "");
  auto recs = records(r.out);
  ASSERT_EQ(recs.size(), 1u);
  const json& j = recs[0];
  EXPECT_EQ(j["status"], "ok");
  EXPECT_TRUE(j["score"].is_number());
  EXPECT_EQ(j["grid"], json({{"rows", 4}, {"cols", 16}, {"cell_rows", 16}, {"cell_cols", 128}}));
  EXPECT_EQ(j["points_in"], sphere_cloud().size());
  EXPECT_EQ(j["intensity_multiplier"], json({{"gamma_ref", 20.0}, {"scale", 0.5}, {"mode", "directional"}}));
  EXPECT_EQ(j["weights"], "uniform");
  EXPECT_EQ(j["empty_cells"], "zero");
  EXPECT_EQ(j["backend"], "reference");
  EXPECT_EQ(j["device"], "cpu");
  EXPECT_FALSE(j.contains("cells"));
}

// The suite's only Vulkan device is lavapipe (tests/CMakeLists.txt): `auto`, the default,
// takes cpu there and every record says so; asking for vulkan still gets lavapipe.
TEST(CliScore, AutoTakesCpuOnLavapipeAndTheRecordSaysWhy) {
  auto r = run_cli("score --cell 16x128 " + quoted(good_bin()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(test::without_input_warnings(r.err), "");  // a choice, not a failure: no warning
  auto recs = records(r.out);
  ASSERT_EQ(recs.size(), 1u);
  EXPECT_EQ(recs[0]["backend"], "cpu");
  EXPECT_EQ(recs[0]["backend_choice"],
            json({{"requested", "auto"},
                  {"reason", "auto: llvmpipe is a CPU device; cpu backend is faster there"}}));
  r = run_cli("score --backend vulkan --cell 16x128 " + quoted(good_bin()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  recs = records(r.out);
  ASSERT_EQ(recs.size(), 1u);
  EXPECT_EQ(recs[0]["backend"], "vulkan");
  EXPECT_NE(recs[0]["device"].get<std::string>().find("llvmpipe"), std::string::npos);
  EXPECT_EQ(recs[0]["backend_choice"], json({{"requested", "vulkan"}, {"reason", "requested"}}));
  r = run_cli("devices");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("--backend auto picks cpu: auto: llvmpipe is a CPU device"),
            std::string::npos)
      << r.out;
}

// A --device that names nothing here is a typo or a missing driver: auto still scores (on
// cpu), but says so on stderr once, not only in the records.
TEST(CliScore, AMistypedDeviceUnderAutoIsAWarning) {
  auto r = run_cli("score --device no-such-gpu --cell 16x128 " + quoted(good_bin()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string err = test::without_input_warnings(r.err);
  EXPECT_NE(err.find("lidarq: warning: no usable Vulkan device matches 'no-such-gpu'"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  auto recs = records(r.out);
  ASSERT_EQ(recs.size(), 1u);
  EXPECT_EQ(recs[0]["backend"], "cpu");
}

TEST(CliScore, NpyImageBringsItsOwnSize) {
  RangeImage im = RangeImage::empty(grid(16, 128));
  for (int p = 0; p < im.geometry.pixels(); ++p) {
    im.range[p] = p % 3 == 0 ? 0.0f : 5.0f + 0.001f * p;
    im.intensity[p] = 0.5f;
  }
  const std::string path = fixture("image.npy");
  ASSERT_TRUE(write_npy(path, im).ok());
  auto r = run_cli("score --backend reference " + quoted(path));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto recs = records(r.out);
  ASSERT_EQ(recs.size(), 1u);
  EXPECT_EQ(recs[0]["grid"], json({{"rows", 4}, {"cols", 2}, {"cell_rows", 4}, {"cell_cols", 64}}));
  const int valid = 16 * 128 - (16 * 128 + 2) / 3;
  EXPECT_EQ(recs[0]["points_in"], valid);
  EXPECT_EQ(recs[0]["points_used"], valid);
  EXPECT_EQ(recs[0]["points_dropped"], json({{"out_of_fov", 0}, {"invalid", 0}}));
}

TEST(CliScore, NoPointInTheFieldOfViewIsNoReturnsNotAnError) {
  PointCloud up;  // everything at +60 degrees elevation, above the HDL-64E's +3
  for (int i = 0; i < 100; ++i) up.push_back(1.0f + 0.01f * i, 0.0f, 2.0f * (1.0f + 0.01f * i), 1.0f);
  const std::string path = fixture("sky.bin");
  ASSERT_TRUE(write_bin(path, up, BinFields::xyzi).ok());
  auto r = run_cli("score --backend reference " + quoted(path));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  auto recs = records(r.out);
  ASSERT_EQ(recs.size(), 1u);
  EXPECT_EQ(recs[0]["status"], "no_returns");
  EXPECT_TRUE(recs[0]["score"].is_null());
  EXPECT_EQ(recs[0]["cells_occupied"], 0);
  EXPECT_EQ(recs[0]["points_used"], 0);
  EXPECT_EQ(recs[0]["points_dropped"]["out_of_fov"], 100);
}

TEST(CliScore, BadFilesAreOneLineNamingTheFileAndTheProblem) {
  const std::string odd = fixture("odd.bin");
  std::ofstream(odd, std::ios::binary) << std::string(20, '\0');
  const std::string csv = fixture("broken.csv");
  std::ofstream(csv) << "1,2,3,4\n5,6,7,8\n9,10,11\n";
  const std::string dtype = fixture("int.npy");
  const std::string shape = fixture("shape.npy");
  {
    std::string h = "{'descr': '<i4', 'fortran_order': False, 'shape': (1, 1, 2), }";
    std::ofstream(dtype, std::ios::binary)
        << std::string("\x93NUMPY\x01\x00", 8) << static_cast<char>(h.size()) << '\0' << h
        << std::string(8, '\0');
    h = "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 2), }";
    std::ofstream(shape, std::ios::binary)
        << std::string("\x93NUMPY\x01\x00", 8) << static_cast<char>(h.size()) << '\0' << h
        << std::string(8, '\0');
  }
  const std::string small_npy = fixture("small.npy");  // 10x10: 4x64 cells do not divide it
  ASSERT_TRUE(write_npy(small_npy, RangeImage::empty(grid(10, 10))).ok());
  const std::string missing = fixture("missing.bin");

  const std::string ref = "score --backend reference ";
  expect_failure(ref + quoted(missing), 1, missing + ": cannot open: No such file or directory");
  expect_failure(ref + quoted(odd), 1, odd + ": size 20 bytes is not a multiple of the 16-byte");
  expect_failure(ref + quoted(csv), 1, csv + ":3: expected 4 numbers like line 1, got 3");
  expect_failure(ref + quoted(dtype), 1, dtype + ": dtype '<i4' not supported");
  expect_failure(ref + quoted(shape), 1, shape + ": shape (1, 2) is not (rows, cols, 2)");
  expect_failure(ref + quoted(small_npy), 1, small_npy + ": cell size 4x64");
  std::ofstream(fixture("frame.las")) << "x";  // it exists: a missing one says so instead
  expect_failure(ref + quoted(fixture("frame.las")), 1, "unsupported file type '.las'");

  // The failed file still gets a record, so a batch never silently loses a frame.
  auto r = run_cli(ref + quoted(missing));
  auto recs = records(r.out);
  ASSERT_EQ(recs.size(), 1u);
  EXPECT_EQ(recs[0]["source"], missing);
  EXPECT_EQ(recs[0]["status"], "error");
  EXPECT_EQ(recs[0]["error_code"], "io");
  EXPECT_NE(recs[0]["error"].get<std::string>().find("cannot open"), std::string::npos);
}

TEST(CliScore, BadOptionsAreUsageErrorsBeforeScoring) {
  const std::string f = " " + quoted(good_bin());
  const std::string ref = "score --backend reference ";
  expect_failure(ref + "--cell 7x64" + f, 2, "7x64");
  expect_failure(ref + "--cell 8x100" + f, 2, "8x100");
  expect_failure(ref + "--cell 8by64" + f, 2, "--cell");
  expect_failure(ref + "--gamma-ref 0" + f, 2, "gamma");
  expect_failure(ref + "--gamma-ref -3" + f, 2, "gamma");
  expect_failure(ref + "--k -1" + f, 2, "k ");
  expect_failure(ref + "--fov-up -30 --fov-down -25" + f, 2, "field of view");
  expect_failure(ref + "--fov-up 3 --fov-down 3" + f, 2, "field of view");
  expect_failure(ref + "--az-min 10 --az-max 10" + f, 2, "azimuth");
  expect_failure(ref + "--weights square" + f, 2, "--weights");
  expect_failure(ref + "--empty-cells drop" + f, 2, "--empty-cells");
  expect_failure(ref + "--fields xyz" + f, 2, "--fields");
  expect_failure("score --backend cuda" + f, 2, "--backend");
  expect_failure("score --rows abc" + f, 2, "--rows");
  expect_failure("score", 2, "FILE");
  expect_failure("frobnicate", 2, "frobnicate");
  // Nothing was scored.
  EXPECT_EQ(run_cli(ref + "--k -1" + f).out, "");
}

TEST(CliScore, OneBadFileAmongSeveralTheOthersAreScored) {
  const std::string missing = fixture("gone.bin");
  auto r = run_cli("score --backend reference " + quoted(good_bin()) + " " + quoted(missing) +
                   " " + quoted(good_bin()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(lines(test::without_input_warnings(r.err)), 1) << r.err;
  EXPECT_NE(r.err.find(missing), std::string::npos) << r.err;
  auto recs = records(r.out);
  ASSERT_EQ(recs.size(), 3u) << r.out;
  EXPECT_EQ(recs[0]["status"], "ok");
  EXPECT_EQ(recs[1]["status"], "error");
  EXPECT_EQ(recs[1]["source"], missing);
  EXPECT_EQ(recs[2]["status"], "ok");
  EXPECT_EQ(recs[0]["score"], recs[2]["score"]);
}

TEST(CliScore, OutputFileIsWrittenWholeAndStdoutStaysEmpty) {
  const std::string out = fixture("scores.jsonl");
  auto r = run_cli("score --backend reference --output " + quoted(out) + " " + quoted(good_bin()) +
                   " " + quoted(good_bin()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_FALSE(fs::exists(out + ".tmp"));
  std::ifstream in(out);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto recs = records(text);
  ASSERT_EQ(recs.size(), 2u);
  EXPECT_EQ(recs[1]["status"], "ok");
}

TEST(CliScore, PcdBinNeedsNoFieldsFlag) {
  PointCloud c = sphere_cloud();
  c.ring.assign(c.size(), 7);
  const std::string path = fixture("sweep.pcd.bin");
  ASSERT_TRUE(write_bin(path, c, BinFields::xyzir).ok());
  auto r = run_cli("score --backend reference " + quoted(path));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(records(r.out).at(0)["points_in"], c.size());
  // Any other name needs --fields xyzir.
  const std::string plain = fixture("sweep5.bin");
  ASSERT_TRUE(write_bin(plain, c, BinFields::xyzir).ok());
  r = run_cli("score --backend reference --fields xyzir " + quoted(plain));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(records(r.out).at(0)["points_in"], c.size());
}

TEST(CliHelp, ListsSubcommandsAndVersion) {
  auto r = run_cli("--help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("score"), std::string::npos);
  EXPECT_NE(r.out.find("demo"), std::string::npos);
  r = run_cli("score --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* flag : {"--rows", "--cell", "--gamma-ref", "--backend", "--device", "--fields",
                           "--cells", "--output", "\"status\": \"error\""})
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
  r = run_cli("--version");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out.rfind("lidarq ", 0), 0u) << r.out;
}

TEST(CliDemo, SyntheticFramesWithoutData) {
  auto r = run_cli("demo --backend reference --data " + quoted(fixture("no-such-dir")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("synthetic"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("lower is more anomalous"), std::string::npos) << r.out;
}

TEST(CliDemo, RealFrames) {
  LIDARQ_REQUIRE_DATA();
  auto r = run_cli("demo --backend reference");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* s : {"kitti_hdl64/000000.bin", "wads_snow_sample/sample.bin", "heavy snow",
                        "fog", "lower is more anomalous"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << " missing in\n" << r.out;
}

TEST(CliScore, KittiFrameScoresTheSameInEveryFormat) {
  // The same points written by the project's own writers score exactly like the .bin.
  LIDARQ_REQUIRE_DATA();
  const std::string bin = test::data_path("kitti_hdl64/000000.bin");
  auto cloud = read_bin(bin, BinFields::xyzi);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  std::vector<std::string> files = {bin};
  for (auto [name, enc] : {std::pair{"ascii", PcdEncoding::ascii}, {"binary", PcdEncoding::binary},
                           {"compressed", PcdEncoding::binary_compressed}}) {
    files.push_back(fixture(std::string("kitti_") + name + ".pcd"));
    ASSERT_TRUE(write_pcd(files.back(), *cloud, enc).ok()) << files.back();
  }
  for (auto [name, enc] : {std::pair{"ascii", PlyEncoding::ascii},
                           {"le", PlyEncoding::binary_little_endian},
                           {"be", PlyEncoding::binary_big_endian}}) {
    files.push_back(fixture(std::string("kitti_") + name + ".ply"));
    ASSERT_TRUE(write_ply(files.back(), *cloud, enc).ok()) << files.back();
  }
  std::string args = "score --backend cpu --gamma-ref 0.29";
  for (const auto& f : files) args += " " + quoted(f);
  auto r = run_cli(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto recs = records(r.out);
  ASSERT_EQ(recs.size(), files.size());
  for (std::size_t i = 1; i < recs.size(); ++i) {
    SCOPED_TRACE(files[i]);
    EXPECT_EQ(recs[i]["status"], "ok");
    EXPECT_EQ(recs[i]["points_in"], recs[0]["points_in"]);
    EXPECT_EQ(recs[i]["score"].get<double>(), recs[0]["score"].get<double>());
  }
}

}  // namespace
}  // namespace lidarq
