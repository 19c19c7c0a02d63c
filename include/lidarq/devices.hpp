#pragma once
// The Vulkan devices lidarq can run on, and how one is chosen: a pure function rates every
// device and says in words why each one was or was not taken (after vk-bootstrap).
//
// Which device a Vulkan scorer uses: ScorerOptions::device if set, else the LIDARQ_DEVICE
// environment variable, else the best one. A selector is an index into list_devices() ("1")
// or a case-insensitive substring of the device name ("llvmpipe"). Without one, the order is
// discrete GPU > integrated GPU > virtual GPU > CPU (lavapipe) > other; lower index breaks ties.
// A device without a compute queue or below Vulkan 1.1 is never chosen.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "lidarq/result.hpp"

namespace lidarq {

enum class DeviceType { other, integrated_gpu, discrete_gpu, virtual_gpu, cpu };
const char* to_string(DeviceType t);

/// What lidarq needs to know about one physical device (VkPhysicalDeviceProperties & co.).
struct DeviceInfo {
  int index = 0;  // position in list_devices()
  std::string name;
  DeviceType type = DeviceType::other;
  uint32_t api_version = 0;  // VK_MAKE_API_VERSION packed
  uint32_t vendor_id = 0;
  uint32_t device_id = 0;
  std::string driver_name;  // e.g. "llvmpipe"; empty before Vulkan 1.2
  std::string driver_info;  // e.g. "Mesa 22.3.6 (LLVM 15.0.6)"
  uint32_t subgroup_size = 0;
  uint32_t subgroup_operations = 0;  // VkSubgroupFeatureFlags
  uint32_t subgroup_stages = 0;      // VkShaderStageFlags
  uint32_t max_shared_memory = 0;    // maxComputeSharedMemorySize, bytes
  uint32_t max_workgroup_invocations = 0;
  std::array<uint32_t, 3> max_workgroup_size{};
  std::array<uint32_t, 3> max_workgroup_count{};
  uint32_t max_storage_buffer_range = 0;
  uint32_t max_texel_buffer_elements = 0;  // maxTexelBufferElements
  // R32_SFLOAT and R32G32B32A32_SFLOAT uniform texel buffers (both mandatory in Vulkan)
  bool float_texel_buffers = false;
  bool shader_float64 = false;
  bool timestamps = false;       // the compute queue can write timestamps
  float timestamp_period = 0.0f; // nanoseconds per tick
  bool has_compute_queue = false;

  /// True when compute shaders may use subgroupAdd and friends.
  bool subgroup_arithmetic() const;
  /// "1.3.230"
  std::string api_string() const;
};

/// Every physical device of the Vulkan loader, in its order.
Result<std::vector<DeviceInfo>> list_devices();

/// The chosen device and one line per device (in list order) on why it was or was not chosen.
struct Selection {
  int index = -1;
  std::vector<std::string> reasons;
};

/// Picks a device for `selector` (an index, a name substring, or empty for the best). Pure;
/// fails with Errc::no_device, the reasons in the message, when no device fits.
Result<Selection> select_device(const std::vector<DeviceInfo>& devices,
                                const std::string& selector);

/// The selector in force: `requested` when not empty, else $LIDARQ_DEVICE, else "".
std::string device_selector(const std::string& requested);

}  // namespace lidarq
