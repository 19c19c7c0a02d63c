// A machine without any Vulkan device: VK_DRIVER_FILES points at a file that does not exist,
// so the loader finds no driver. The library must still score (on cpu), `auto` must say why it
// picked cpu, and both `lidarq scan` and the Monitor must start and say what happened.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "lidarq/fallback_scorer.hpp"
#include "lidarq/io.hpp"
#include "lidarq/monitor.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;

RangeImage test_image() { return test::random_image(16, 128, 3, 7); }
MetricConfig small_cells() { return test::cells_of(8, 32); }
using namespace std::chrono_literals;

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

class NoVulkan : public ::testing::Test {
 protected:
  // Child processes (the CLI) inherit it too.
  void SetUp() override {
    ::setenv("VK_DRIVER_FILES", "/nonexistent/lidarq-no-driver.json", 1);
    ::unsetenv("VK_ICD_FILENAMES");
    ::unsetenv("VK_ADD_DRIVER_FILES");
    ::unsetenv("LIDARQ_DEVICE");
  }
};

TEST_F(NoVulkan, TheVulkanBackendCannotBeMade) {
  auto s = make_scorer(Backend::vulkan);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, Errc::no_device) << s.error().message;
}

TEST_F(NoVulkan, AutoPicksCpuAndSaysWhy) {
  const BackendChoice c = resolve_backend(Backend::automatic, "");
  EXPECT_EQ(c.backend, Backend::cpu);
  EXPECT_TRUE(contains(c.reason, "auto: no Vulkan device")) << c.reason;
  auto s = FallbackScorer::create(Backend::automatic);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ((*s)->backend(), Backend::cpu);
  EXPECT_FALSE((*s)->on_fallback());  // nothing failed: auto chose cpu
  EXPECT_FALSE((*s)->take_warning().has_value());
}

TEST_F(NoVulkan, AskingForVulkanFallsBackToCpuWithOneWarning) {
  auto made = FallbackScorer::create(Backend::vulkan);
  ASSERT_TRUE(made.ok()) << made.error().message;
  FallbackScorer& s = **made;
  EXPECT_EQ(s.backend(), Backend::cpu);
  EXPECT_TRUE(s.on_fallback());
  auto w = s.take_warning();
  ASSERT_TRUE(w.has_value());
  EXPECT_TRUE(contains(*w, "no_device")) << *w;
  EXPECT_TRUE(contains(*w, "scoring on the cpu backend")) << *w;
  EXPECT_FALSE(s.take_warning().has_value());  // once
  const RangeImage im = test_image();
  const ScoredFrame got = s.score_frame(im, small_cells());
  ASSERT_TRUE(got.score.ok()) << got.score.error().message;
  EXPECT_EQ(got.backend, Backend::cpu);
  EXPECT_EQ(got.device, "cpu");
  auto want = make_reference_scorer()->score(im, small_cells());
  ASSERT_TRUE(want.ok() && want->score && got.score->score);
  EXPECT_NEAR(*got.score->score, *want->score, 1e-9);
  // Without a fallback the missing device is the caller's error.
  FallbackOptions none;
  none.fallback.reset();
  auto refused = FallbackScorer::create(Backend::vulkan, none);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, Errc::no_device);
}

TEST_F(NoVulkan, TheMonitorStartsOnCpuAndItsFirstReportSaysWhy) {
  for (Backend requested : {Backend::automatic, Backend::vulkan}) {
    SCOPED_TRACE(to_string(requested));
    MonitorOptions o;
    o.setup.geometry.rows = 16;
    o.setup.geometry.cols = 128;
    o.setup.geometry.row_elevation_deg.clear();  // uniform rows for this small grid
    o.setup.metric = small_cells();
    o.backend = requested;
    o.backpressure = Backpressure::block;
    auto made = Monitor::create(o);
    ASSERT_TRUE(made.ok()) << made.error().message;
    Monitor& mon = **made;
    EXPECT_EQ(mon.backend(), Backend::cpu);
    EXPECT_EQ(mon.backend_choice().requested, requested);
    for (int i = 0; i < 2; ++i) ASSERT_TRUE(mon.submit(test_image(), i).ok());
    mon.close();
    std::vector<MonitorReport> reports;
    while (auto r = mon.poll()) reports.push_back(std::move(*r));
    ASSERT_EQ(reports.size(), 2u);
    for (const auto& r : reports) {
      EXPECT_EQ(r.backend, Backend::cpu);
      EXPECT_NE(r.state, HealthState::fault);
      EXPECT_TRUE(r.score.has_value());
    }
    EXPECT_TRUE(reports[1].warning.empty()) << reports[1].warning;
    if (requested == Backend::vulkan) {
      EXPECT_TRUE(contains(reports[0].warning, "no_device")) << reports[0].warning;
      EXPECT_EQ(mon.counters().fallbacks, 1u);
    } else {
      EXPECT_TRUE(reports[0].warning.empty()) << reports[0].warning;
      EXPECT_TRUE(contains(mon.backend_choice().reason, "no Vulkan device"));
      EXPECT_EQ(mon.counters().fallbacks, 0u);
    }
  }
}

// Points on a sphere of 10..40 m.
PointCloud sphere_cloud(unsigned seed) {
  PointCloud c;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> az(-3.14159f, 3.14159f), el(-0.4f, 0.04f), r(10, 40);
  for (int i = 0; i < 30000; ++i) {
    const float a = az(rng), e = el(rng), d = r(rng);
    c.push_back(d * std::cos(e) * std::cos(a), d * std::cos(e) * std::sin(a), d * std::sin(e), 0.3f);
  }
  return c;
}

fs::path frames_dir(const std::string& name) {
  const fs::path dir = fs::path(test::temp_dir()) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (int i = 0; i < 2; ++i)
    EXPECT_TRUE(write_bin((dir / ("00000" + std::to_string(i) + ".bin")).string(),
                          sphere_cloud(static_cast<unsigned>(i)), BinFields::xyzi));
  return dir;
}

std::vector<nlohmann::json> records_of(const std::string& out) {
  std::vector<nlohmann::json> records;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);)
    if (!line.empty()) records.push_back(nlohmann::json::parse(line));
  return records;
}

TEST_F(NoVulkan, ScanByDefaultRunsOnCpuAndEachRecordSaysWhy) {
  const fs::path dir = frames_dir("novk_auto");
  auto r = test::run_cli("scan '" + dir.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(contains(test::without_input_warnings(r.err), "warning")) << r.err;  // it chose
  const auto records = records_of(r.out);
  ASSERT_EQ(records.size(), 2u) << r.out;
  for (const auto& rec : records) {
    EXPECT_EQ(rec["backend"], "cpu") << rec.dump();
    EXPECT_EQ(rec["device"], "cpu") << rec.dump();
    EXPECT_EQ(rec["backend_choice"]["requested"], "auto") << rec.dump();
    EXPECT_TRUE(contains(rec["backend_choice"]["reason"].get<std::string>(), "no Vulkan device"))
        << rec.dump();
    EXPECT_TRUE(rec["score"].is_number()) << rec.dump();
  }
}

TEST_F(NoVulkan, ScanAskedForVulkanWarnsOnceAndRunsOnCpu) {
  const fs::path dir = frames_dir("novk_vulkan");
  auto r = test::run_cli("scan '" + dir.string() + "' --backend vulkan");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string err = test::without_input_warnings(r.err);
  const auto first = err.find("warning");
  ASSERT_NE(first, std::string::npos) << r.err;
  EXPECT_EQ(err.find("warning", first + 1), std::string::npos) << "more than once: " << r.err;
  EXPECT_TRUE(contains(r.err, "no_device")) << r.err;
  const auto records = records_of(r.out);
  ASSERT_EQ(records.size(), 2u) << r.out;
  for (const auto& rec : records) {
    EXPECT_EQ(rec["backend"], "cpu") << rec.dump();
    EXPECT_EQ(rec["backend_choice"]["requested"], "vulkan") << rec.dump();
  }
}

TEST_F(NoVulkan, DevicesSaysWhatAutoPicks) {
  auto r = test::run_cli("devices");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "--backend auto picks cpu: auto: no Vulkan device")) << r.out;
  r = test::run_cli("devices --json");
  EXPECT_EQ(r.exit_code, 1);
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["auto"]["backend"], "cpu") << r.out;
}

}  // namespace
}  // namespace lidarq
