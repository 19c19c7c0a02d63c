// select_device() and the `auto` backend choice on fabricated device lists: no GPU needed.

#include <gtest/gtest.h>
#include <vulkan/vulkan_core.h>

#include <cstdlib>

#include "lidarq/backend.hpp"
#include "lidarq/devices.hpp"

namespace lidarq {
namespace {

DeviceInfo fake(int index, const std::string& name, DeviceType type) {
  DeviceInfo d;
  d.index = index;
  d.name = name;
  d.type = type;
  d.api_version = VK_API_VERSION_1_3;
  d.has_compute_queue = true;
  d.subgroup_size = 32;
  return d;
}

std::vector<DeviceInfo> machine() {
  auto cpu = fake(0, "llvmpipe (LLVM 15.0.6, 256 bits)", DeviceType::cpu);
  cpu.driver_info = "Mesa 22.3.6 (LLVM 15.0.6)";
  return {cpu, fake(1, "Intel(R) UHD Graphics 630", DeviceType::integrated_gpu),
          fake(2, "NVIDIA GeForce RTX 3080", DeviceType::discrete_gpu)};
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(DeviceSelection, PrefersDiscreteThenIntegratedThenCpu) {
  auto all = machine();
  auto s = select_device(all, "");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->index, 2);
  ASSERT_EQ(s->reasons.size(), 3u);
  EXPECT_TRUE(contains(s->reasons[0], "llvmpipe (LLVM 15.0.6, 256 bits) (Mesa 22.3.6 (LLVM 15.0.6))"))
      << s->reasons[0];
  EXPECT_TRUE(contains(s->reasons[0], "type CPU, discrete GPU preferred")) << s->reasons[0];
  EXPECT_TRUE(contains(s->reasons[2], "selected")) << s->reasons[2];

  all.pop_back();
  s = select_device(all, "");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->index, 1);
  EXPECT_TRUE(contains(s->reasons[0], "integrated GPU preferred")) << s->reasons[0];
}

TEST(DeviceSelection, CpuDeviceIsEligible) {
  auto s = select_device({fake(0, "llvmpipe", DeviceType::cpu)}, "");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->index, 0);
}

TEST(DeviceSelection, VirtualBeatsCpuAndOtherIsLast) {
  auto s = select_device({fake(0, "other", DeviceType::other), fake(1, "cpu", DeviceType::cpu),
                          fake(2, "virtio", DeviceType::virtual_gpu)},
                         "");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->index, 2);
}

TEST(DeviceSelection, EqualTypesTakeTheLowerIndex) {
  auto s = select_device({fake(0, "gpu a", DeviceType::discrete_gpu),
                          fake(1, "gpu b", DeviceType::discrete_gpu)},
                         "");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->index, 0);
  EXPECT_TRUE(contains(s->reasons[1], "lower index preferred")) << s->reasons[1];
}

TEST(DeviceSelection, ByIndexOverridesTheRating) {
  auto s = select_device(machine(), "0");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->index, 0);
  EXPECT_TRUE(contains(s->reasons[2], "not index 0")) << s->reasons[2];
}

TEST(DeviceSelection, IndexOutOfRangeFails) {
  auto s = select_device(machine(), "3");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, Errc::no_device);
  EXPECT_TRUE(contains(s.error().message, "out of range")) << s.error().message;
}

TEST(DeviceSelection, ByNameIsACaseInsensitiveSubstring) {
  auto s = select_device(machine(), "LLVMpipe");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->index, 0);
  EXPECT_TRUE(contains(s->reasons[2], "does not match 'LLVMpipe'")) << s->reasons[2];

  s = select_device(machine(), "geforce");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->index, 2);
}

TEST(DeviceSelection, NameWithoutMatchListsEveryReason) {
  auto s = select_device(machine(), "radeon");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, Errc::no_device);
  EXPECT_TRUE(contains(s.error().message, "no usable Vulkan device for 'radeon'"));
  EXPECT_TRUE(contains(s.error().message, "[0] llvmpipe")) << s.error().message;
  EXPECT_TRUE(contains(s.error().message, "[2] NVIDIA")) << s.error().message;
}

TEST(DeviceSelection, RejectsVulkan10AndDevicesWithoutCompute) {
  auto old = fake(0, "old gpu", DeviceType::discrete_gpu);
  old.api_version = VK_API_VERSION_1_0;
  auto no_compute = fake(1, "display only", DeviceType::discrete_gpu);
  no_compute.has_compute_queue = false;
  auto cpu = fake(2, "llvmpipe", DeviceType::cpu);

  auto s = select_device({old, no_compute, cpu}, "");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->index, 2);
  EXPECT_TRUE(contains(s->reasons[0], "rejected: Vulkan 1.0.0, 1.1 required")) << s->reasons[0];
  EXPECT_TRUE(contains(s->reasons[1], "rejected: no compute queue")) << s->reasons[1];

  auto none = select_device({old, no_compute}, "");
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, Errc::no_device);
  EXPECT_TRUE(contains(none.error().message, "1.1 required")) << none.error().message;
  EXPECT_TRUE(contains(none.error().message, "no compute queue")) << none.error().message;

  auto by_index = select_device({old, no_compute, cpu}, "1");
  ASSERT_FALSE(by_index.ok());
  EXPECT_TRUE(contains(by_index.error().message, "no compute queue"));
}

TEST(DeviceSelection, EmptyListFails) {
  auto s = select_device({}, "");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, Errc::no_device);
}

TEST(DeviceSelection, OptionBeatsEnvironmentBeatsAutomatic) {
  ::unsetenv("LIDARQ_DEVICE");
  EXPECT_EQ(device_selector(""), "");
  ::setenv("LIDARQ_DEVICE", "llvmpipe", 1);
  EXPECT_EQ(device_selector(""), "llvmpipe");
  EXPECT_EQ(device_selector("1"), "1");
  ::unsetenv("LIDARQ_DEVICE");
}

// ---- --backend auto ----

TEST(BackendChoice, AutoTakesTheHardwareGpu) {
  auto h100 = fake(1, "NVIDIA H100 80GB HBM3", DeviceType::discrete_gpu);
  const auto c = choose_backend(Backend::automatic, {fake(0, "llvmpipe", DeviceType::cpu), h100}, "");
  EXPECT_EQ(c.requested, Backend::automatic);
  EXPECT_EQ(c.backend, Backend::vulkan);
  EXPECT_EQ(c.reason, "auto: NVIDIA H100 80GB HBM3 (discrete GPU)");
  for (DeviceType t : {DeviceType::integrated_gpu, DeviceType::virtual_gpu}) {
    const auto g = choose_backend(Backend::automatic, {fake(0, "gpu", t)}, "");
    EXPECT_EQ(g.backend, Backend::vulkan) << to_string(t);
    EXPECT_TRUE(contains(g.reason, to_string(t))) << g.reason;
  }
}

TEST(BackendChoice, AutoTakesCpuOnLavapipeOrNothing) {
  auto lvp = fake(0, "llvmpipe (LLVM 15.0.6, 256 bits)", DeviceType::cpu);
  lvp.driver_name = "llvmpipe";
  auto c = choose_backend(Backend::automatic, {lvp}, "");
  EXPECT_EQ(c.backend, Backend::cpu);
  EXPECT_EQ(c.reason, "auto: llvmpipe is a CPU device; cpu backend is faster there");
  c = choose_backend(Backend::automatic, {fake(0, "odd", DeviceType::other)}, "");
  EXPECT_EQ(c.backend, Backend::cpu) << c.reason;
  c = choose_backend(Backend::automatic, {}, "");
  EXPECT_EQ(c.backend, Backend::cpu);
  EXPECT_TRUE(contains(c.reason, "no Vulkan device")) << c.reason;
  auto old = fake(0, "old GPU", DeviceType::discrete_gpu);
  old.api_version = VK_API_VERSION_1_0;  // unusable: no device auto could run on
  c = choose_backend(Backend::automatic, {old}, "");
  EXPECT_EQ(c.backend, Backend::cpu);
  EXPECT_TRUE(contains(c.reason, "no usable Vulkan device")) << c.reason;
}

TEST(BackendChoice, ADeviceSelectorMeansVulkanEvenOnLavapipe) {
  auto c = choose_backend(Backend::automatic, machine(), "llvmpipe");
  EXPECT_EQ(c.backend, Backend::vulkan);
  EXPECT_TRUE(contains(c.reason, "'llvmpipe'")) << c.reason;
  EXPECT_TRUE(c.warning.empty()) << c.warning;
  c = choose_backend(Backend::automatic, machine(), "no such device");
  EXPECT_EQ(c.backend, Backend::cpu);
  EXPECT_TRUE(contains(c.reason, "no such device")) << c.reason;
  // A selector that matches nothing is worth a warning, not only a reason in the records.
  EXPECT_TRUE(contains(c.warning, "'no such device'")) << c.warning;
  EXPECT_TRUE(contains(c.warning, "cpu backend")) << c.warning;
  EXPECT_TRUE(choose_backend(Backend::automatic, machine(), "").warning.empty());
}

TEST(BackendChoice, AnExplicitBackendIsTakenAsItIs) {
  for (Backend b : {Backend::reference, Backend::cpu, Backend::vulkan}) {
    const auto c = choose_backend(b, machine(), "");
    EXPECT_EQ(c.backend, b);
    EXPECT_EQ(c.requested, b);
    EXPECT_EQ(c.reason, "requested");
  }
  // lavapipe stays a first-class device when asked for.
  auto lvp = fake(0, "llvmpipe", DeviceType::cpu);
  EXPECT_EQ(choose_backend(Backend::vulkan, {lvp}, "").backend, Backend::vulkan);
}

TEST(BackendNames, ParseAndPrintRoundTrip) {
  for (const std::string& name : backend_names()) {
    auto b = parse_backend(name);
    ASSERT_TRUE(b.ok()) << name;
    EXPECT_EQ(to_string(*b), name);
  }
  EXPECT_EQ(backend_names().front(), "auto");
  auto bad = parse_backend("cuda");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, Errc::invalid_argument);
  EXPECT_TRUE(contains(bad.error().message, "auto, reference, cpu, vulkan")) << bad.error().message;
}

TEST(DeviceInfoTest, SubgroupArithmeticNeedsTheOpsAndTheComputeStage) {
  DeviceInfo d;
  d.subgroup_operations = VK_SUBGROUP_FEATURE_BASIC_BIT | VK_SUBGROUP_FEATURE_ARITHMETIC_BIT;
  d.subgroup_stages = VK_SHADER_STAGE_FRAGMENT_BIT;
  EXPECT_FALSE(d.subgroup_arithmetic());
  d.subgroup_stages |= VK_SHADER_STAGE_COMPUTE_BIT;
  EXPECT_TRUE(d.subgroup_arithmetic());
  d.subgroup_operations = VK_SUBGROUP_FEATURE_BASIC_BIT;
  EXPECT_FALSE(d.subgroup_arithmetic());
  d.api_version = VK_MAKE_API_VERSION(0, 1, 2, 198);
  EXPECT_EQ(d.api_string(), "1.2.198");
}

TEST(ListDevices, DescribesTheInstalledDevices) {
  auto devices = list_devices();
  if (!devices.ok() || devices->empty())
    GTEST_SKIP() << "no Vulkan device: "
                 << (devices.ok() ? std::string("none listed") : devices.error().message);
  for (const DeviceInfo& d : *devices) {
    SCOPED_TRACE(d.name);
    EXPECT_FALSE(d.name.empty());
    EXPECT_GE(d.max_workgroup_invocations, 128u);  // the spec's minimum
    EXPECT_GE(d.max_shared_memory, 16384u);
    EXPECT_GT(d.subgroup_size, 0u);
  }
  auto s = select_device(*devices, "");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->reasons.size(), devices->size());
}

}  // namespace
}  // namespace lidarq
