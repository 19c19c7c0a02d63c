#pragma once
// Storage buffers and their memory. A buffer the host reads or writes is mapped directly when
// the device has host-visible device-local memory (lavapipe, integrated GPUs, ReBAR), and
// otherwise lives in device-local memory behind a host-visible staging twin that the command
// buffer copies to or from.

#include <vulkan/vulkan.h>

#include <optional>

#include "lidarq/result.hpp"
#include "vulkan/handles.hpp"

namespace lidarq::vk {

/// One VkBuffer with its own memory, mapped for its lifetime when host-visible.
class Buffer {
 public:
  /// `required`/`preferred`: VkMemoryPropertyFlags the memory type must/should have.
  static Result<Buffer> create(const Device& device, VkDeviceSize size, VkBufferUsageFlags usage,
                               VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred);
  Buffer() = default;
  Buffer(Buffer&& o) noexcept;
  Buffer& operator=(Buffer&& o) noexcept;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  ~Buffer();

  VkBuffer get() const { return buffer_; }
  VkDeviceSize size() const { return size_; }
  /// The mapping, or nullptr when the memory is not host-visible.
  void* mapped() const { return mapped_; }
  /// Makes host writes visible to the device (a no-op on coherent memory).
  Status flush() const;
  /// Makes device writes visible to the host (a no-op on coherent memory).
  Status invalidate() const;

 private:
  void reset();

  VkDevice device_ = VK_NULL_HANDLE;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkDeviceSize size_ = 0;
  void* mapped_ = nullptr;
  bool coherent_ = true;
};

/// Which way the host moves a HostBuffer's contents.
enum class HostAccess { write, read };

/// A storage buffer the host fills or reads: mapped directly where possible, else staged.
class HostBuffer {
 public:
  /// `force_staging` takes the staged path even where direct mapping works (to test it).
  static Result<HostBuffer> create(const Device& device, VkDeviceSize size, HostAccess access,
                                   bool force_staging);
  HostBuffer() = default;

  /// The buffer the shaders bind.
  VkBuffer device_buffer() const { return device_.get(); }
  VkDeviceSize size() const { return device_.size(); }
  /// Where the host writes or reads the contents.
  void* host() const { return staged() ? staging_->mapped() : device_.mapped(); }
  bool staged() const { return staging_.has_value(); }
  const Buffer* staging() const { return staging_ ? &*staging_ : nullptr; }
  /// After host writes / before host reads.
  Status flush() const { return staged() ? staging_->flush() : device_.flush(); }
  Status invalidate() const { return staged() ? staging_->invalidate() : device_.invalidate(); }

 private:
  Buffer device_;
  std::optional<Buffer> staging_;
};

/// A device-only storage buffer.
Result<Buffer> make_device_buffer(const Device& device, VkDeviceSize size);
/// A storage buffer in host-visible, coherent memory, mapped (device-local where possible):
/// for the few bytes the host and a shader both touch between two submissions.
Result<Buffer> make_mapped_buffer(const Device& device, VkDeviceSize size);

}  // namespace lidarq::vk
