// `lidarq score` and `lidarq scan` with --projection device: the clouds go to the Vulkan device
// (FallbackScorer::start_points) and the host never builds their images, yet every record is
// the one --projection host writes, the "projection" field aside: scores, point counts, the
// input checks' warnings and the trouble map (from the image read back after scoring). A
// device lost mid-run still falls back, the kept clouds projected on the host.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "lidarq/io.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string quoted(const std::string& s) { return "'" + s + "'"; }

std::vector<json> records_of(const std::string& text) {
  std::vector<json> out;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);)
    if (!line.empty()) out.push_back(json::parse(line));
  return out;
}

// The records of `lidarq ARGS --projection P`, each checked to say P was used, without it.
std::vector<json> run_projected(const std::string& args, const std::string& projection) {
  auto r = test::run_cli(args + " --projection " + projection);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  auto records = records_of(r.out);
  for (json& rec : records) {
    EXPECT_EQ(rec.value("projection", ""), projection) << rec.dump();
    rec.erase("projection");
  }
  return records;
}

// Every field of every record equal, both ways (vulkan on lavapipe, validation on).
void expect_same_records(const std::string& args) {
  const auto host = run_projected(args, "host");
  const auto device = run_projected(args, "device");
  ASSERT_FALSE(host.empty());
  ASSERT_EQ(host.size(), device.size());
  for (std::size_t i = 0; i < host.size(); ++i) {
    EXPECT_EQ(host[i]["status"], "ok") << host[i].dump();
    EXPECT_EQ(device[i], host[i]) << "record " << i;
  }
}

// A frame of points on a sphere of 10..40 m: every column and most rows get returns.
PointCloud sphere_cloud(unsigned seed) {
  PointCloud c;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> az(-3.14159f, 3.14159f), el(-0.4f, 0.04f), r(10, 40);
  for (int i = 0; i < 30000; ++i) {
    const float a = az(rng), e = el(rng), d = r(rng);
    c.push_back(d * std::cos(e) * std::cos(a), d * std::cos(e) * std::sin(a), d * std::sin(e),
                0.3f);
  }
  return c;
}

// A frame the input checks warn about (constant intensity, too few returns per beam, several
// beams to a row): written once per process.
std::string warning_frame() {
  const std::string path = test::fixture("device_projection_sphere.bin");
  if (!fs::exists(path)) EXPECT_TRUE(write_bin(path, sphere_cloud(7), BinFields::xyzi));
  return path;
}

std::string kitti_frames() {
  std::string out;
  for (int i = 0; i < 6; ++i)
    out += " " + quoted(test::data_path("kitti_hdl64/00000" + std::to_string(i) + ".bin"));
  return out;
}

TEST(CliDeviceProjection, ScoreRecordsEqualTheHostsOnKittiAndAWarningFrame) {
  LIDARQ_REQUIRE_DATA();
  const std::string warns = quoted(warning_frame());
  auto host = test::run_cli("score --backend vulkan --projection host " + warns);
  ASSERT_EQ(host.exit_code, 0) << host.err;
  ASSERT_GE(records_of(host.out).at(0)["warnings"].size(), 2u) << host.out;
  expect_same_records("score --backend vulkan --cells " +
                      quoted(test::data_path("kitti_hdl64/000000.bin")) + " " +
                      quoted(test::data_path("kitti_fov_crop/000008.bin")) + " " + warns);
}

TEST(CliDeviceProjection, ScanRecordsEqualTheHostsWithTwoFramesInFlight) {
  LIDARQ_REQUIRE_DATA();
  expect_same_records("scan --backend vulkan" + kitti_frames() + " " + quoted(warning_frame()));
}

TEST(CliDeviceProjection, DeviceNeedsVulkanAndRowsFromElevation) {
  LIDARQ_REQUIRE_DATA();
  const std::string frame = quoted(test::data_path("kitti_hdl64/000000.bin"));
  auto cpu = test::run_cli("score --backend cpu --projection device " + frame);
  EXPECT_EQ(cpu.exit_code, 2) << cpu.err;
  EXPECT_NE(cpu.err.find("--projection device needs --backend vulkan"), std::string::npos)
      << cpu.err;
  auto rings = test::run_cli("scan --backend vulkan --projection device --rows-from ring "
                             "--fields xyzir " + frame);
  EXPECT_EQ(rings.exit_code, 2) << rings.err;
  EXPECT_NE(rings.err.find("rows from rings"), std::string::npos) << rings.err;
  // auto: lavapipe is a CPU device, so the host projects (its projection is the faster there).
  auto automatic = test::run_cli("score --backend vulkan " + frame);
  ASSERT_EQ(automatic.exit_code, 0) << automatic.err;
  EXPECT_EQ(records_of(automatic.out).at(0)["projection"], "host") << automatic.out;
}

TEST(CliDeviceProjection, ADeviceLostMidScanProjectsTheKeptCloudsOnTheHost) {
  const fs::path dir = fs::path(test::temp_dir()) / "device_projection_fault";
  fs::remove_all(dir);
  fs::create_directories(dir);
  constexpr int kFrames = 4;
  for (int i = 0; i < kFrames; ++i)
    ASSERT_TRUE(write_bin((dir / ("00000" + std::to_string(i) + ".bin")).string(),
                          sphere_cloud(static_cast<unsigned>(i)), BinFields::xyzi));
  const std::string args = "scan " + quoted(dir.string());
  auto cpu = test::run_cli(args + " --backend cpu");
  ASSERT_EQ(cpu.exit_code, 0) << cpu.err;
  // A device-projected frame submits twice (the points' classification, then the image and
  // the scoring): frames 0 and 1 go out, frame 0 is collected, frame 2's first submit is lost.
  ::setenv("LIDARQ_INJECT_FAULT", "submit:device_lost:4", 1);
  auto lost = test::run_cli(args + " --backend vulkan --projection device");
  ::unsetenv("LIDARQ_INJECT_FAULT");
  ASSERT_EQ(lost.exit_code, 0) << lost.err;
  EXPECT_NE(lost.err.find("VK_ERROR_DEVICE_LOST"), std::string::npos) << lost.err;
  const auto want = records_of(cpu.out);
  const auto got = records_of(lost.out);
  ASSERT_EQ(got.size(), static_cast<std::size_t>(kFrames)) << lost.out;
  EXPECT_EQ(got[0]["backend"], "vulkan") << got[0].dump();
  EXPECT_EQ(got[0]["projection"], "device") << got[0].dump();
  for (int i = 1; i < kFrames; ++i) {
    EXPECT_EQ(got[i]["backend"], "cpu") << got[i].dump();
    EXPECT_EQ(got[i]["projection"], "host") << got[i].dump();
    // Projected on the host after the loss: the cpu run's frame exactly.
    for (const char* key : {"score", "points_in", "points_used", "warnings", "trouble"})
      EXPECT_EQ(got[i][key], want[i][key]) << key << " of frame " << i;
  }
}

}  // namespace
}  // namespace lidarq
