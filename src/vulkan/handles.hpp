#pragma once
// One small move-only RAII class per Vulkan concept, each built by a static create() that
// returns Result<T>: a handle is owned from the moment it exists, so no early return leaks.
// Objects that belong to a VkDevice must be destroyed before it (members declared after it).

#include <vulkan/vulkan.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <utility>

#include "lidarq/devices.hpp"
#include "lidarq/result.hpp"
#include "vulkan/fault_injection.hpp"

namespace lidarq {
class ValidationLog;
}

namespace lidarq::vk {

/// The VkResult's name ("VK_ERROR_DEVICE_LOST").
const char* result_name(VkResult r);
/// An Error for a failed call: Errc::device_lost, ::out_of_memory, ::no_device or ::vulkan, with
/// the VkResult.
Error vk_error(VkResult r, const char* call);
/// Success, or the error of a failed call. Every result passes through the fault injector
/// (fault_injection.hpp), so tests can make any checked call fail the way a device would.
inline Status check(VkResult r, const char* call) {
  r = injected_result(r, call);
  if (r == VK_SUCCESS) return {};
  return vk_error(r, call);
}

/// Records a global memory barrier: `src_access` writes of `src_stage` become visible to
/// `dst_access` of `dst_stage`.
inline void memory_barrier(VkCommandBuffer cmd, VkPipelineStageFlags src_stage,
                           VkAccessFlags src_access, VkPipelineStageFlags dst_stage,
                           VkAccessFlags dst_access) {
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, src_access, dst_access};
  vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 1, &b, 0, nullptr, 0, nullptr);
}

/// Owns one handle of a device-level object and destroys it with `Destroy`.
template <class T, auto Destroy>
class DeviceHandle {
 public:
  DeviceHandle() = default;
  DeviceHandle(VkDevice device, T handle) : device_(device), handle_(handle) {}
  DeviceHandle(DeviceHandle&& o) noexcept
      : device_(o.device_), handle_(std::exchange(o.handle_, VK_NULL_HANDLE)) {}
  DeviceHandle& operator=(DeviceHandle&& o) noexcept {
    if (this != &o) {
      reset();
      device_ = o.device_;
      handle_ = std::exchange(o.handle_, VK_NULL_HANDLE);
    }
    return *this;
  }
  DeviceHandle(const DeviceHandle&) = delete;
  DeviceHandle& operator=(const DeviceHandle&) = delete;
  ~DeviceHandle() { reset(); }

  T get() const { return handle_; }
  VkDevice device() const { return device_; }
  void reset() {
    if (handle_ != VK_NULL_HANDLE) Destroy(device_, handle_, nullptr);
    handle_ = VK_NULL_HANDLE;
  }

 private:
  VkDevice device_ = VK_NULL_HANDLE;
  T handle_ = VK_NULL_HANDLE;
};

/// The Vulkan instance, with the validation layer and a debug messenger when a log is given.
class Instance {
 public:
  /// Creates an instance; with a log, fails unless VK_LAYER_KHRONOS_validation is installed.
  static Result<Instance> create(std::shared_ptr<ValidationLog> log);
  Instance() = default;  // empty, for members filled later
  Instance(Instance&& o) noexcept;
  Instance& operator=(Instance&& o) noexcept;
  Instance(const Instance&) = delete;
  Instance& operator=(const Instance&) = delete;
  ~Instance();

  VkInstance get() const { return instance_; }
  /// Physical devices in the loader's order, with what lidarq knows of each.
  Result<std::vector<VkPhysicalDevice>> physical_devices() const;

 private:
  void reset();

  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  // The messenger's user data: held here so it outlives the device and vkDestroyInstance.
  std::shared_ptr<ValidationLog> log_;
};

/// The first queue family with compute, and its timestampValidBits.
struct ComputeQueue {
  uint32_t family = 0;
  uint32_t timestamp_bits = 0;
};
std::optional<ComputeQueue> find_compute_queue(VkPhysicalDevice physical);

/// Reads the properties, limits and queues of a physical device.
DeviceInfo describe(VkPhysicalDevice physical, int index);

/// A logical device with one compute queue.
class Device {
 public:
  static Result<Device> create(VkPhysicalDevice physical, const DeviceInfo& info);
  Device() = default;  // empty, for members filled later
  Device(Device&& o) noexcept;
  Device& operator=(Device&& o) noexcept;
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;
  ~Device();

  VkDevice get() const { return device_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return family_; }
  const DeviceInfo& info() const { return info_; }
  const VkPhysicalDeviceMemoryProperties& memory() const { return memory_; }
  uint32_t timestamp_valid_bits() const { return timestamp_bits_; }

 private:
  void reset();

  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t family_ = 0;
  uint32_t timestamp_bits_ = 0;
  DeviceInfo info_;
  VkPhysicalDeviceMemoryProperties memory_{};
};

class ShaderModule : public DeviceHandle<VkShaderModule, &vkDestroyShaderModule> {
 public:
  using DeviceHandle::DeviceHandle;
  static Result<ShaderModule> create(VkDevice device, std::span<const uint32_t> spirv);
};

class DescriptorSetLayout
    : public DeviceHandle<VkDescriptorSetLayout, &vkDestroyDescriptorSetLayout> {
 public:
  using DeviceHandle::DeviceHandle;
  /// Bindings 0..storage_buffers-1, each one storage buffer visible to compute, then
  /// `texel_buffers` uniform texel buffers.
  static Result<DescriptorSetLayout> create(VkDevice device, uint32_t storage_buffers,
                                            uint32_t texel_buffers = 0);
};

class PipelineLayout : public DeviceHandle<VkPipelineLayout, &vkDestroyPipelineLayout> {
 public:
  using DeviceHandle::DeviceHandle;
  static Result<PipelineLayout> create(VkDevice device, VkDescriptorSetLayout set_layout,
                                       uint32_t push_constant_bytes);
};

class Pipeline : public DeviceHandle<VkPipeline, &vkDestroyPipeline> {
 public:
  using DeviceHandle::DeviceHandle;
  /// A compute pipeline whose workgroup size is specialization constant `workgroup_size_id`.
  static Result<Pipeline> create(VkDevice device, VkPipelineLayout layout,
                                 VkShaderModule module, uint32_t workgroup_size_id,
                                 uint32_t workgroup_size);
  /// A compute pipeline with 32-bit specialization constants (id, value).
  static Result<Pipeline> create(VkDevice device, VkPipelineLayout layout,
                                 VkShaderModule module,
                                 std::span<const std::pair<uint32_t, uint32_t>> constants);
};

/// A typed view of a buffer's first `bytes` (a texel buffer's descriptor).
class BufferView : public DeviceHandle<VkBufferView, &vkDestroyBufferView> {
 public:
  using DeviceHandle::DeviceHandle;
  static Result<BufferView> create(VkDevice device, VkBuffer buffer, VkFormat format,
                                   VkDeviceSize bytes);
};

/// A pool that holds descriptor sets of storage buffers (and texel buffers); the sets die
/// with it.
class DescriptorPool : public DeviceHandle<VkDescriptorPool, &vkDestroyDescriptorPool> {
 public:
  using DeviceHandle::DeviceHandle;
  static Result<DescriptorPool> create(VkDevice device, uint32_t sets, uint32_t storage_buffers,
                                       uint32_t texel_buffers = 0);
  Result<VkDescriptorSet> allocate(VkDescriptorSetLayout layout) const;
};

/// A pool of resettable command buffers; the buffers die with it.
class CommandPool : public DeviceHandle<VkCommandPool, &vkDestroyCommandPool> {
 public:
  using DeviceHandle::DeviceHandle;
  static Result<CommandPool> create(VkDevice device, uint32_t queue_family);
  Result<VkCommandBuffer> allocate() const;
};

class Fence : public DeviceHandle<VkFence, &vkDestroyFence> {
 public:
  using DeviceHandle::DeviceHandle;
  static Result<Fence> create(VkDevice device);
};

class QueryPool : public DeviceHandle<VkQueryPool, &vkDestroyQueryPool> {
 public:
  using DeviceHandle::DeviceHandle;
  static Result<QueryPool> create_timestamps(VkDevice device, uint32_t count);
};

}  // namespace lidarq::vk
