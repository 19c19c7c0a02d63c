// Device faults at the library's device boundary, injected through vk::check
// (src/vulkan/fault_injection.hpp): device creation refused, VK_ERROR_DEVICE_LOST from a submit
// or fence wait mid-run, VK_ERROR_OUT_OF_DEVICE_MEMORY from an allocation. Each must come back
// as an Error with the right Errc and the VkResult, never a crash or a hang; a scorer whose
// device was lost must refuse every later frame; and the validation layers must have nothing
// to say about the teardown that follows.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "io/file_bytes.hpp"
#include "lidarq/io.hpp"
#include "lidarq/scorer.hpp"
#include "support/test_env.hpp"
#include "vulkan/fault_injection.hpp"

namespace lidarq {
namespace {

using vk::FaultPoint;

RangeImage test_image() { return test::random_image(16, 128, 7, 11); }

class DeviceFaults : public ::testing::Test {
 protected:
  // The scorer's next frame succeeds and matches the reference: a fault left nothing behind.
  void expect_scores_like_reference(Scorer& sc) {
    auto got = sc.score(image_, config_);
    ASSERT_TRUE(got.ok()) << got.error().message;
    auto want = make_reference_scorer()->score(image_, config_);
    ASSERT_TRUE(want.ok() && got->score && want->score);
    EXPECT_NEAR(*got->score, *want->score, 1e-4);
  }
  void SetUp() override { vk::clear_faults(); }
  void TearDown() override {
    vk::clear_faults();
    scorer_.reset();  // teardown after a fault is part of what is checked
    test::expect_no_validation_messages(*log_);
  }
  Result<std::unique_ptr<Scorer>> make() {
    ScorerOptions options;
    options.validation = log_;
    return make_scorer(Backend::vulkan, options);
  }
  // Builds the scorer, failing the test if that fails.
  Scorer& scorer() {
    if (!scorer_) {
      auto s = make();
      EXPECT_TRUE(s.ok()) << s.error().message;
      if (s) scorer_ = std::move(s).value();
    }
    return *scorer_;
  }

  std::shared_ptr<ValidationLog> log_ = std::make_shared<ValidationLog>();
  std::unique_ptr<Scorer> scorer_;
  RangeImage image_ = test_image();
  MetricConfig config_;
};

TEST_F(DeviceFaults, DeviceCreationRefusedIsNoDevice) {
  vk::inject_fault(FaultPoint::create_device, VK_ERROR_INITIALIZATION_FAILED);
  auto s = make();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, Errc::no_device) << s.error().message;
  EXPECT_EQ(s.error().vk_result, VK_ERROR_INITIALIZATION_FAILED);
  EXPECT_NE(s.error().message.find("vkCreateDevice"), std::string::npos) << s.error().message;
}

TEST_F(DeviceFaults, NoDriverIsNoDevice) {
  vk::inject_fault(FaultPoint::create_instance, VK_ERROR_INCOMPATIBLE_DRIVER);
  auto s = make();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, Errc::no_device) << s.error().message;
  EXPECT_EQ(s.error().vk_result, VK_ERROR_INCOMPATIBLE_DRIVER);
}

TEST_F(DeviceFaults, DeviceLostAtSubmitMidRunPoisonsTheScorer) {
  Scorer& sc = scorer();
  ASSERT_NE(scorer_, nullptr);
  vk::inject_fault(FaultPoint::submit, VK_ERROR_DEVICE_LOST, 2);
  for (int frame = 0; frame < 2; ++frame) {
    auto ok = sc.score(image_, config_);
    ASSERT_TRUE(ok.ok()) << "frame " << frame << ": " << ok.error().message;
    EXPECT_EQ(ok->status, FrameStatus::ok);
  }
  auto lost = sc.score(image_, config_);
  ASSERT_FALSE(lost.ok());
  EXPECT_EQ(lost.error().code, Errc::device_lost) << lost.error().message;
  EXPECT_EQ(lost.error().vk_result, VK_ERROR_DEVICE_LOST);
  EXPECT_NE(lost.error().message.find("vkQueueSubmit"), std::string::npos) << lost.error().message;

  // Even with the device "back", the scorer must not go on: its state after a loss is unknown.
  vk::clear_faults();
  for (int frame = 0; frame < 2; ++frame) {
    auto after = sc.score(image_, config_);
    ASSERT_FALSE(after.ok());
    EXPECT_EQ(after.error().code, Errc::device_lost);
    EXPECT_NE(after.error().message.find("create a new scorer"), std::string::npos)
        << after.error().message;
  }
  auto batch = sc.score_batch(std::span<const RangeImage>(&image_, 1), config_);
  ASSERT_FALSE(batch.ok());
  EXPECT_EQ(batch.error().code, Errc::device_lost);
}

TEST_F(DeviceFaults, DeviceLostAtFenceWaitIsDeviceLost) {
  Scorer& sc = scorer();
  ASSERT_NE(scorer_, nullptr);
  vk::inject_fault(FaultPoint::wait, VK_ERROR_DEVICE_LOST, 1);
  ASSERT_TRUE(sc.score(image_, config_).ok());
  auto lost = sc.score(image_, config_);
  ASSERT_FALSE(lost.ok());
  EXPECT_EQ(lost.error().code, Errc::device_lost) << lost.error().message;
  EXPECT_EQ(lost.error().vk_result, VK_ERROR_DEVICE_LOST);
  EXPECT_FALSE(sc.score(image_, config_).ok());
}

// Lost at the first fence wait with two frames in flight: both collects report the loss (the
// second frame's fence may well signal, but nothing from that device is trusted), later
// starts are refused, and the teardown with nothing in flight is clean.
TEST_F(DeviceFaults, DeviceLostWithTwoFramesInFlightLosesBoth) {
  Scorer& sc = scorer();
  ASSERT_NE(scorer_, nullptr);
  ASSERT_EQ(sc.max_in_flight(), 2);
  vk::inject_fault(FaultPoint::wait, VK_ERROR_DEVICE_LOST, 0);
  auto first = sc.start(image_, config_);
  auto second = sc.start(image_, config_);
  ASSERT_TRUE(first.ok() && second.ok());
  auto lost = sc.collect(*first);
  ASSERT_FALSE(lost.ok());
  EXPECT_EQ(lost.error().code, Errc::device_lost) << lost.error().message;
  // The device "recovers": the second fence really signals, and still the frame is lost.
  vk::clear_faults();
  auto also_lost = sc.collect(*second);
  ASSERT_FALSE(also_lost.ok());
  EXPECT_EQ(also_lost.error().code, Errc::device_lost) << also_lost.error().message;
  auto later = sc.start(image_, config_);
  ASSERT_FALSE(later.ok());
  EXPECT_EQ(later.error().code, Errc::device_lost);
  EXPECT_FALSE(sc.score(image_, config_).ok());
}

// Lost at the submit of a second frame while the first is in flight: the second start fails
// with device_lost, and the first, already on the device, is reported lost at collect.
TEST_F(DeviceFaults, DeviceLostAtTheSecondSubmitLosesTheFrameInFlight) {
  Scorer& sc = scorer();
  ASSERT_NE(scorer_, nullptr);
  vk::inject_fault(FaultPoint::submit, VK_ERROR_DEVICE_LOST, 1);
  auto first = sc.start(image_, config_);
  ASSERT_TRUE(first.ok()) << first.error().message;
  auto second = sc.start(image_, config_);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.error().code, Errc::device_lost) << second.error().message;
  vk::clear_faults();
  auto collected = sc.collect(*first);
  ASSERT_FALSE(collected.ok());
  EXPECT_EQ(collected.error().code, Errc::device_lost);
}

TEST_F(DeviceFaults, AFreshScorerAfterALossScoresLikeTheReference) {
  {
    Scorer& sc = scorer();
    ASSERT_NE(scorer_, nullptr);
    vk::inject_fault(FaultPoint::submit, VK_ERROR_DEVICE_LOST);
    ASSERT_FALSE(sc.score(image_, config_).ok());
    vk::clear_faults();
    scorer_.reset();
  }
  expect_scores_like_reference(scorer());
}

TEST_F(DeviceFaults, OutOfDeviceMemoryIsOutOfMemoryAndRecoverable) {
  Scorer& sc = scorer();
  ASSERT_NE(scorer_, nullptr);
  // Buffers are allocated for the first frame: that is where an exhausted heap shows.
  vk::inject_fault(FaultPoint::allocate, VK_ERROR_OUT_OF_DEVICE_MEMORY);
  auto oom = sc.score(image_, config_);
  ASSERT_FALSE(oom.ok());
  EXPECT_EQ(oom.error().code, Errc::out_of_memory) << oom.error().message;
  EXPECT_EQ(oom.error().vk_result, VK_ERROR_OUT_OF_DEVICE_MEMORY);
  EXPECT_NE(oom.error().message.find("vkAllocateMemory"), std::string::npos) << oom.error().message;

  // Memory is not the device: once it is available again, the same scorer gives right scores.
  vk::clear_faults();
  expect_scores_like_reference(sc);
}

TEST_F(DeviceFaults, AllocationFailingPartWayThroughLeavesAUsableScorer) {
  Scorer& sc = scorer();
  ASSERT_NE(scorer_, nullptr);
  // The first frame allocates several buffers; fail each one in turn.
  for (int pass = 1; pass <= 3; ++pass) {
    vk::inject_fault(FaultPoint::allocate, VK_ERROR_OUT_OF_DEVICE_MEMORY, pass);
    auto r = sc.score(image_, config_);
    if (r) continue;  // fewer allocations than `pass`: nothing failed
    EXPECT_EQ(r.error().code, Errc::out_of_memory) << "pass " << pass << ": " << r.error().message;
  }
  vk::clear_faults();
  expect_scores_like_reference(sc);
}

TEST(FaultSpec, ReadsTheEnvironmentFormatAndRefusesWhatItCannotRead) {
  vk::clear_faults();
  EXPECT_TRUE(vk::inject_faults_from_spec("submit:device_lost:2").ok());
  EXPECT_TRUE(vk::inject_faults_from_spec("allocate:out_of_device_memory:0,create_device:initialization_failed:1").ok());
  for (const char* bad : {"submit", "submit:device_lost", "nowhere:device_lost:1",
                          "submit:melted:1", "submit:device_lost:-1", "submit:device_lost:2x",
                          "submit:device_lost:1,bogus"}) {
    auto r = vk::inject_faults_from_spec(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.error().code, Errc::invalid_argument);
    EXPECT_NE(r.error().message.find("LIDARQ_INJECT_FAULT"), std::string::npos) << r.error().message;
  }
  // The armed faults answer in place of a success, after the given number of passes.
  EXPECT_EQ(vk::injected_result(VK_SUCCESS, "vkCreateDevice"), VK_SUCCESS);
  EXPECT_EQ(vk::injected_result(VK_SUCCESS, "vkCreateDevice"), VK_ERROR_INITIALIZATION_FAILED);
  EXPECT_EQ(vk::injected_result(VK_SUCCESS, "vkAllocateMemory"), VK_ERROR_OUT_OF_DEVICE_MEMORY);
  EXPECT_EQ(vk::injected_result(VK_SUCCESS, "vkCreateBuffer"), VK_SUCCESS);
  vk::clear_faults();
  EXPECT_EQ(vk::injected_result(VK_SUCCESS, "vkAllocateMemory"), VK_SUCCESS);
}

// A frame of points on a sphere of 10..40 m: every column and most rows get returns.
PointCloud sphere_cloud(unsigned seed) {
  PointCloud c;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> az(-3.14159f, 3.14159f), el(-0.4f, 0.04f), r(10, 40);
  for (int i = 0; i < 60000; ++i) {
    const float a = az(rng), e = el(rng), d = r(rng);
    c.push_back(d * std::cos(e) * std::cos(a), d * std::cos(e) * std::sin(a), d * std::sin(e), 0.3f);
  }
  return c;
}

// Runs `lidarq ARGS` with LIDARQ_INJECT_FAULT=spec in its environment only.
test::CommandResult run_cli_with_fault(const std::string& spec, const std::string& args) {
  ::setenv("LIDARQ_INJECT_FAULT", spec.c_str(), 1);
  auto r = test::run_cli(args);
  ::unsetenv("LIDARQ_INJECT_FAULT");
  return r;
}

TEST(CliDeviceFaults, ScanFallsBackToCpuWhenTheDeviceIsLostMidRun) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(test::temp_dir()) / "fault_scan";
  fs::remove_all(dir);
  fs::create_directories(dir / "frames");
  constexpr int kFrames = 5;
  for (int i = 0; i < kFrames; ++i)
    ASSERT_TRUE(write_bin((dir / "frames" / ("00000" + std::to_string(i) + ".bin")).string(),
                          sphere_cloud(static_cast<unsigned>(i)), BinFields::xyzi));
  const fs::path out = dir / "out.jsonl";
  auto r = run_cli_with_fault("submit:device_lost:2", "scan '" + (dir / "frames").string() +
                                                          "' --backend vulkan --output '" +
                                                          out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("VK_ERROR_DEVICE_LOST"), std::string::npos) << r.err;
  auto text = io::read_file(out.string());
  ASSERT_TRUE(text.ok()) << text.error().message;
  std::istringstream lines(*text);
  std::vector<nlohmann::json> records;
  for (std::string line; std::getline(lines, line);)
    if (!line.empty()) records.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(records.size(), static_cast<std::size_t>(kFrames)) << *text;
  // The scan keeps two frames in flight: frames 0 and 1 are submitted, frame 0 is collected,
  // and frame 2's submit (the third) is lost. Frame 1, on the device when it was lost, is
  // rescored on cpu with frame 2 and every later frame.
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(records[i]["status"], "ok") << records[i].dump();
    EXPECT_EQ(records[i]["backend"], i < 1 ? "vulkan" : "cpu") << records[i].dump();
    EXPECT_TRUE(records[i]["score"].is_number()) << records[i].dump();
  }
}

TEST(CliDeviceFaults, ScanWithoutADeviceRunsOnCpu) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(test::temp_dir()) / "fault_scan_nodev";
  fs::remove_all(dir);
  fs::create_directories(dir);
  ASSERT_TRUE(write_bin((dir / "000000.bin").string(), sphere_cloud(1), BinFields::xyzi));
  auto r = run_cli_with_fault("create_device:initialization_failed:0",
                              "scan '" + dir.string() + "' --backend vulkan");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no_device"), std::string::npos) << r.err;
  auto rec = nlohmann::json::parse(r.out.substr(0, r.out.find('\n')));
  EXPECT_EQ(rec["backend"], "cpu") << r.out;
  EXPECT_TRUE(rec["score"].is_number()) << r.out;
}

}  // namespace
}  // namespace lidarq
