#include "vulkan/buffer.hpp"

#include <fmt/format.h>

namespace lidarq::vk {
namespace {

std::optional<uint32_t> pick_memory_type(const VkPhysicalDeviceMemoryProperties& memory,
                                         uint32_t allowed, VkMemoryPropertyFlags required,
                                         VkMemoryPropertyFlags preferred) {
  std::optional<uint32_t> fallback;
  for (uint32_t i = 0; i < memory.memoryTypeCount; ++i) {
    if (!(allowed & (1u << i))) continue;
    const VkMemoryPropertyFlags f = memory.memoryTypes[i].propertyFlags;
    if ((f & required) != required) continue;
    if ((f & preferred) == preferred) return i;
    if (!fallback) fallback = i;
  }
  return fallback;
}

// Texel usage too: the scorer's inputs are also read through a texel view (shader_config.h).
constexpr VkBufferUsageFlags kStorageUsage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                             VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
                                             VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                             VK_BUFFER_USAGE_TRANSFER_DST_BIT;

}  // namespace

Result<Buffer> Buffer::create(const Device& device, VkDeviceSize size, VkBufferUsageFlags usage,
                              VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred) {
  Buffer b;
  b.device_ = device.get();
  b.size_ = size;
  VkBufferCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  info.size = size;
  info.usage = usage;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  LIDARQ_TRY(check(vkCreateBuffer(b.device_, &info, nullptr, &b.buffer_), "vkCreateBuffer"));

  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(b.device_, b.buffer_, &req);
  auto type = pick_memory_type(device.memory(), req.memoryTypeBits, required, preferred);
  if (!type)
    return fail(Errc::unsupported,
                fmt::format("no memory type with properties {:#x} for a buffer", required));
  VkMemoryAllocateInfo alloc{};
  alloc.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
  alloc.allocationSize = req.size;
  alloc.memoryTypeIndex = *type;
  LIDARQ_TRY(check(vkAllocateMemory(b.device_, &alloc, nullptr, &b.memory_), "vkAllocateMemory"));
  LIDARQ_TRY(check(vkBindBufferMemory(b.device_, b.buffer_, b.memory_, 0), "vkBindBufferMemory"));

  const VkMemoryPropertyFlags flags = device.memory().memoryTypes[*type].propertyFlags;
  b.coherent_ = (flags & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT) != 0;
  if (flags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT)
    LIDARQ_TRY(check(vkMapMemory(b.device_, b.memory_, 0, VK_WHOLE_SIZE, 0, &b.mapped_),
                     "vkMapMemory"));
  return b;
}

Buffer::Buffer(Buffer&& o) noexcept
    : device_(o.device_),
      buffer_(std::exchange(o.buffer_, VK_NULL_HANDLE)),
      memory_(std::exchange(o.memory_, VK_NULL_HANDLE)),
      size_(o.size_),
      mapped_(std::exchange(o.mapped_, nullptr)),
      coherent_(o.coherent_) {}

Buffer& Buffer::operator=(Buffer&& o) noexcept {
  if (this != &o) {
    reset();
    device_ = o.device_;
    buffer_ = std::exchange(o.buffer_, VK_NULL_HANDLE);
    memory_ = std::exchange(o.memory_, VK_NULL_HANDLE);
    size_ = o.size_;
    mapped_ = std::exchange(o.mapped_, nullptr);
    coherent_ = o.coherent_;
  }
  return *this;
}

Buffer::~Buffer() { reset(); }

void Buffer::reset() {
  if (buffer_ != VK_NULL_HANDLE) vkDestroyBuffer(device_, buffer_, nullptr);
  if (memory_ != VK_NULL_HANDLE) vkFreeMemory(device_, memory_, nullptr);  // unmaps too
  buffer_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
  mapped_ = nullptr;
}

Status Buffer::flush() const {
  if (coherent_ || !mapped_) return {};
  VkMappedMemoryRange range{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE, nullptr, memory_, 0,
                            VK_WHOLE_SIZE};
  return check(vkFlushMappedMemoryRanges(device_, 1, &range), "vkFlushMappedMemoryRanges");
}

Status Buffer::invalidate() const {
  if (coherent_ || !mapped_) return {};
  VkMappedMemoryRange range{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE, nullptr, memory_, 0,
                            VK_WHOLE_SIZE};
  return check(vkInvalidateMappedMemoryRanges(device_, 1, &range),
               "vkInvalidateMappedMemoryRanges");
}

Result<HostBuffer> HostBuffer::create(const Device& device, VkDeviceSize size, HostAccess access,
                                      bool force_staging) {
  const VkMemoryPropertyFlags cached =
      access == HostAccess::read ? VK_MEMORY_PROPERTY_HOST_CACHED_BIT : 0;
  HostBuffer h;
  if (!force_staging) {
    // Direct only when some memory is both device-local and host-visible.
    auto direct = Buffer::create(device, size, kStorageUsage,
                                 VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT |
                                     VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT,
                                 cached);
    if (direct) {
      h.device_ = std::move(direct).value();
      return h;
    }
    if (direct.error().code != Errc::unsupported) return direct.error();
  }
  auto device_side = make_device_buffer(device, size);
  if (!device_side) return device_side.error();
  auto staging = Buffer::create(device, size,
                                VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT, cached);
  if (!staging) return staging.error();
  h.device_ = std::move(device_side).value();
  h.staging_ = std::move(staging).value();
  return h;
}

Result<Buffer> make_device_buffer(const Device& device, VkDeviceSize size) {
  return Buffer::create(device, size, kStorageUsage, 0, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
}

Result<Buffer> make_mapped_buffer(const Device& device, VkDeviceSize size) {
  return Buffer::create(device, size, kStorageUsage,
                        VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT,
                        VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
}

}  // namespace lidarq::vk
