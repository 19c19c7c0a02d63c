#include "vulkan/handles.hpp"

#include <array>
#include <vector>

#include <fmt/format.h>

namespace lidarq::vk {

const char* result_name(VkResult r) {
  switch (r) {
#define LIDARQ_CASE(x) \
  case x: return #x;
    LIDARQ_CASE(VK_SUCCESS)
    LIDARQ_CASE(VK_NOT_READY)
    LIDARQ_CASE(VK_TIMEOUT)
    LIDARQ_CASE(VK_INCOMPLETE)
    LIDARQ_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    LIDARQ_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    LIDARQ_CASE(VK_ERROR_INITIALIZATION_FAILED)
    LIDARQ_CASE(VK_ERROR_DEVICE_LOST)
    LIDARQ_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    LIDARQ_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    LIDARQ_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    LIDARQ_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    LIDARQ_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    LIDARQ_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    LIDARQ_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    LIDARQ_CASE(VK_ERROR_FRAGMENTED_POOL)
    LIDARQ_CASE(VK_ERROR_UNKNOWN)
    LIDARQ_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
    LIDARQ_CASE(VK_ERROR_INVALID_EXTERNAL_HANDLE)
    LIDARQ_CASE(VK_ERROR_FRAGMENTATION)
#undef LIDARQ_CASE
    default: return "VkResult";
  }
}

Error vk_error(VkResult r, const char* call) {
  Errc code = Errc::vulkan;
  if (r == VK_ERROR_DEVICE_LOST) code = Errc::device_lost;
  // What vkCreateInstance / vkCreateDevice answer when there is no driver or it cannot start a
  // device: for a caller that falls back to the cpu, the same as having no device.
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED) code = Errc::no_device;
  if (r == VK_ERROR_OUT_OF_HOST_MEMORY || r == VK_ERROR_OUT_OF_DEVICE_MEMORY ||
      r == VK_ERROR_OUT_OF_POOL_MEMORY)
    code = Errc::out_of_memory;
  return fail(code, fmt::format("{} failed: {} ({})", call, result_name(r), static_cast<int>(r)),
              static_cast<int32_t>(r));
}

std::optional<ComputeQueue> find_compute_queue(VkPhysicalDevice physical) {
  uint32_t count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &count, families.data());
  for (uint32_t i = 0; i < count; ++i)
    if (families[i].queueFlags & VK_QUEUE_COMPUTE_BIT)
      return ComputeQueue{i, families[i].timestampValidBits};
  return std::nullopt;
}

Result<Device> Device::create(VkPhysicalDevice physical, const DeviceInfo& info) {
  const auto compute = find_compute_queue(physical);
  if (!compute) return fail(Errc::no_device, info.name + " has no compute queue");
  Device d;
  d.family_ = compute->family;
  d.timestamp_bits_ = compute->timestamp_bits;

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo queue{};
  queue.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
  queue.queueFamilyIndex = d.family_;
  queue.queueCount = 1;
  queue.pQueuePriorities = &priority;
  VkDeviceCreateInfo create{};
  create.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
  create.queueCreateInfoCount = 1;
  create.pQueueCreateInfos = &queue;
  // The device projection computes ranges and pixel coordinates in double, as the host does.
  VkPhysicalDeviceFeatures features{};
  features.shaderFloat64 = info.shader_float64 ? VK_TRUE : VK_FALSE;
  create.pEnabledFeatures = &features;
  LIDARQ_TRY(check(vkCreateDevice(physical, &create, nullptr, &d.device_), "vkCreateDevice"));
  d.info_ = info;
  vkGetDeviceQueue(d.device_, d.family_, 0, &d.queue_);
  vkGetPhysicalDeviceMemoryProperties(physical, &d.memory_);
  return d;
}

Device::Device(Device&& o) noexcept
    : device_(std::exchange(o.device_, VK_NULL_HANDLE)),
      queue_(o.queue_),
      family_(o.family_),
      timestamp_bits_(o.timestamp_bits_),
      info_(std::move(o.info_)),
      memory_(o.memory_) {}

Device& Device::operator=(Device&& o) noexcept {
  if (this != &o) {
    reset();
    device_ = std::exchange(o.device_, VK_NULL_HANDLE);
    queue_ = o.queue_;
    family_ = o.family_;
    timestamp_bits_ = o.timestamp_bits_;
    info_ = std::move(o.info_);
    memory_ = o.memory_;
  }
  return *this;
}

Device::~Device() { reset(); }

void Device::reset() {
  if (device_ == VK_NULL_HANDLE) return;
  vkDeviceWaitIdle(device_);  // nothing may still run on what is about to go
  vkDestroyDevice(device_, nullptr);
  device_ = VK_NULL_HANDLE;
}

Result<ShaderModule> ShaderModule::create(VkDevice device, std::span<const uint32_t> spirv) {
  VkShaderModuleCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO;
  info.codeSize = spirv.size_bytes();
  info.pCode = spirv.data();
  VkShaderModule m = VK_NULL_HANDLE;
  LIDARQ_TRY(check(vkCreateShaderModule(device, &info, nullptr, &m), "vkCreateShaderModule"));
  return ShaderModule(device, m);
}

Result<DescriptorSetLayout> DescriptorSetLayout::create(VkDevice device,
                                                        uint32_t storage_buffers,
                                                        uint32_t texel_buffers) {
  std::vector<VkDescriptorSetLayoutBinding> bindings(storage_buffers + texel_buffers);
  for (uint32_t i = 0; i < storage_buffers + texel_buffers; ++i)
    bindings[i] = {i,
                   i < storage_buffers ? VK_DESCRIPTOR_TYPE_STORAGE_BUFFER
                                       : VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                   1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  VkDescriptorSetLayoutCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
  info.bindingCount = static_cast<uint32_t>(bindings.size());
  info.pBindings = bindings.data();
  VkDescriptorSetLayout l = VK_NULL_HANDLE;
  LIDARQ_TRY(check(vkCreateDescriptorSetLayout(device, &info, nullptr, &l),
                   "vkCreateDescriptorSetLayout"));
  return DescriptorSetLayout(device, l);
}

Result<PipelineLayout> PipelineLayout::create(VkDevice device, VkDescriptorSetLayout set_layout,
                                              uint32_t push_constant_bytes) {
  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_constant_bytes};
  VkPipelineLayoutCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
  info.setLayoutCount = 1;
  info.pSetLayouts = &set_layout;
  info.pushConstantRangeCount = 1;
  info.pPushConstantRanges = &range;
  VkPipelineLayout l = VK_NULL_HANDLE;
  LIDARQ_TRY(check(vkCreatePipelineLayout(device, &info, nullptr, &l), "vkCreatePipelineLayout"));
  return PipelineLayout(device, l);
}

Result<Pipeline> Pipeline::create(VkDevice device, VkPipelineLayout layout,
                                  VkShaderModule module, uint32_t workgroup_size_id,
                                  uint32_t workgroup_size) {
  const std::pair<uint32_t, uint32_t> constant{workgroup_size_id, workgroup_size};
  return create(device, layout, module, std::span(&constant, 1));
}

Result<Pipeline> Pipeline::create(VkDevice device, VkPipelineLayout layout,
                                  VkShaderModule module,
                                  std::span<const std::pair<uint32_t, uint32_t>> constants) {
  std::vector<VkSpecializationMapEntry> entries;
  std::vector<uint32_t> values;
  for (const auto& [id, value] : constants) {
    entries.push_back({id, static_cast<uint32_t>(values.size() * sizeof(uint32_t)),
                       sizeof(uint32_t)});
    values.push_back(value);
  }
  const VkSpecializationInfo spec{static_cast<uint32_t>(entries.size()), entries.data(),
                                  values.size() * sizeof(uint32_t), values.data()};
  VkComputePipelineCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO;
  info.stage = {};
  info.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  info.stage.module = module;
  info.stage.pName = "main";
  info.stage.pSpecializationInfo = &spec;
  info.layout = layout;
  VkPipeline p = VK_NULL_HANDLE;
  LIDARQ_TRY(check(vkCreateComputePipelines(device, VK_NULL_HANDLE, 1, &info, nullptr, &p),
                   "vkCreateComputePipelines"));
  return Pipeline(device, p);
}

Result<DescriptorPool> DescriptorPool::create(VkDevice device, uint32_t sets,
                                              uint32_t storage_buffers, uint32_t texel_buffers) {
  const std::array<VkDescriptorPoolSize, 2> sizes{
      {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, storage_buffers},
       {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, texel_buffers}}};
  VkDescriptorPoolCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
  info.maxSets = sets;
  info.poolSizeCount = texel_buffers > 0 ? 2u : 1u;
  info.pPoolSizes = sizes.data();
  VkDescriptorPool p = VK_NULL_HANDLE;
  LIDARQ_TRY(check(vkCreateDescriptorPool(device, &info, nullptr, &p), "vkCreateDescriptorPool"));
  return DescriptorPool(device, p);
}

Result<BufferView> BufferView::create(VkDevice device, VkBuffer buffer, VkFormat format,
                                     VkDeviceSize bytes) {
  VkBufferViewCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO;
  info.buffer = buffer;
  info.format = format;
  info.offset = 0;
  info.range = bytes;
  VkBufferView v = VK_NULL_HANDLE;
  LIDARQ_TRY(check(vkCreateBufferView(device, &info, nullptr, &v), "vkCreateBufferView"));
  return BufferView(device, v);
}

Result<VkDescriptorSet> DescriptorPool::allocate(VkDescriptorSetLayout layout) const {
  VkDescriptorSetAllocateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
  info.descriptorPool = get();
  info.descriptorSetCount = 1;
  info.pSetLayouts = &layout;
  VkDescriptorSet set = VK_NULL_HANDLE;
  LIDARQ_TRY(check(vkAllocateDescriptorSets(device(), &info, &set), "vkAllocateDescriptorSets"));
  return set;
}

Result<CommandPool> CommandPool::create(VkDevice device, uint32_t queue_family) {
  VkCommandPoolCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
  info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  info.queueFamilyIndex = queue_family;
  VkCommandPool p = VK_NULL_HANDLE;
  LIDARQ_TRY(check(vkCreateCommandPool(device, &info, nullptr, &p), "vkCreateCommandPool"));
  return CommandPool(device, p);
}

Result<VkCommandBuffer> CommandPool::allocate() const {
  VkCommandBufferAllocateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  info.commandPool = get();
  info.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  info.commandBufferCount = 1;
  VkCommandBuffer cb = VK_NULL_HANDLE;
  LIDARQ_TRY(check(vkAllocateCommandBuffers(device(), &info, &cb), "vkAllocateCommandBuffers"));
  return cb;
}

Result<Fence> Fence::create(VkDevice device) {
  VkFenceCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
  VkFence f = VK_NULL_HANDLE;
  LIDARQ_TRY(check(vkCreateFence(device, &info, nullptr, &f), "vkCreateFence"));
  return Fence(device, f);
}

Result<QueryPool> QueryPool::create_timestamps(VkDevice device, uint32_t count) {
  VkQueryPoolCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
  info.queryType = VK_QUERY_TYPE_TIMESTAMP;
  info.queryCount = count;
  VkQueryPool q = VK_NULL_HANDLE;
  LIDARQ_TRY(check(vkCreateQueryPool(device, &info, nullptr, &q), "vkCreateQueryPool"));
  return QueryPool(device, q);
}

}  // namespace lidarq::vk
