#pragma once
// What one submission in flight owns: its input, intermediate and result buffers, the
// descriptor set that binds them, a command buffer, a fence and two timestamp queries. The
// Vulkan scorer keeps two, so one frame can be uploaded and submitted while the other computes
// (Scorer::start / collect); a synchronous score uses whichever is free.

#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "lidarq/metric.hpp"
#include "lidarq/range_image.hpp"
#include "lidarq/result.hpp"
#include "vulkan/buffer.hpp"
#include "vulkan/frame_plan.hpp"
#include "vulkan/handles.hpp"

namespace lidarq::vk {

/// Records a submission's kernels into `cmd`, with the slot's descriptor set `set` to bind.
using RecordKernels = std::function<Status(VkCommandBuffer cmd, VkDescriptorSet set)>;

class SubmissionSlot {
 public:
  /// A slot with its command buffer, fence and descriptor set; buffers come with reserve().
  /// `query` is the first of its two timestamp queries in `timestamps` (none when null).
  static Result<SubmissionSlot> create(const Device& device, const CommandPool& commands,
                                       const DescriptorPool& descriptors,
                                       VkDescriptorSetLayout layout, VkQueryPool timestamps,
                                       uint32_t query, bool force_staging);

  /// Submits `images` (plan.frames of them, stackable) in one call, so the steps cannot come
  /// out of order: grows the buffers to `plan` (counting each new one in `allocations`) and
  /// rebinds them, writes the stacked image, records the upload, `kernels` and the read-back
  /// between the two timestamps, and submits. The slot is busy until wait() returns; then
  /// read_back() has the frames.
  Status submit(const vk::FramePlan& plan, std::span<const RangeImage> images,
                const RecordKernels& kernels, int& allocations);
  /// submit() for one frame whose ranges and intensities `kernels` put into inputs_buffer()
  /// on the device (the device projection): only the row angles of `geometry` are written.
  Status submit_projected(const vk::FramePlan& plan, const ImageGeometry& geometry,
                          const RecordKernels& kernels, int& allocations);
  /// The buffer the scoring kernels read the image from (valid after a submit).
  VkBuffer inputs_buffer() const { return inputs_.device_buffer(); }
  /// Records `kernels` alone between the timestamps and submits them, with no buffers and no
  /// frames: the empty-submission probe. The slot is busy until wait() returns.
  Status submit_probe(const RecordKernels& kernels);
  /// Waits (bounded) for the submission; reads the timestamps into device_time_ms(). The slot
  /// is free again afterwards unless the device was lost or did not finish in time.
  Status wait();
  /// Frame f of the finished submission, from its cells' and its frame's results.
  FrameScore read_back(uint32_t f) const;
  /// read_back into `out`, its vectors reused.
  void read_back(uint32_t f, FrameScore& out) const;

  bool busy() const { return busy_; }
  /// The plan of the last submit().
  const vk::FramePlan& plan() const { return plan_; }
  std::optional<double> device_time_ms() const { return device_time_ms_; }

 private:
  SubmissionSlot() = default;

  // The steps of submit(), in its order.
  // Makes the buffers hold `plan` (growing, never shrinking) and rebinds them if any was
  // replaced; counts each new buffer in `allocations`.
  Status reserve(const vk::FramePlan& plan, int& allocations);
  // Writes the stacked image of `images` into the input buffer (layout: upload() in the .cpp).
  Status upload(std::span<const RangeImage> images, int cell_rows);
  // Writes each row's elevation relative to its cell's top row.
  static void write_angles(const ImageGeometry& g, float* angles, int cell_rows);
  // The cell grid of a frame of `rows` rows under plan_.
  GridShape grid_of(int rows) const;
  // Resets and begins the command buffer with the first timestamp.
  Status begin_commands();
  // Records the copy from staging into the input buffer, if staged, and the barrier after it.
  void record_upload(const vk::FramePlan& plan) const;
  // Records the copies of the results into their staging buffers, if staged, and the barrier
  // that makes them visible to the host.
  void record_readback(const vk::FramePlan& plan) const;
  // Ends the command buffer with the second timestamp.
  Status end_commands();
  // The commands of a frame (upload, `kernels`, readback) recorded, the plan kept, submitted.
  Status record_and_submit(const vk::FramePlan& plan, const RecordKernels& kernels);
  // Submits the recorded command buffer; the slot is busy until wait() returns.
  Status queue_submit();

  VkDevice device_ = VK_NULL_HANDLE;
  const Device* owner_ = nullptr;  // the scorer's device, which outlives its slots
  bool force_staging_ = false;
  HostBuffer inputs_;
  // inputs_ as R32_SFLOAT and as R32G32B32A32_SFLOAT texels (kBindingInputTexels, ...Quads)
  std::array<BufferView, 2> inputs_views_;
  Buffer stats_;
  Buffer partials_;
  HostBuffer results_;
  HostBuffer frames_;
  VkDescriptorSet set_ = VK_NULL_HANDLE;  // freed with the pool
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;  // freed with the pool
  Fence fence_;
  VkQueryPool timestamps_ = VK_NULL_HANDLE;
  uint32_t query_ = 0;
  bool descriptors_stale_ = true;
  bool busy_ = false;
  vk::FramePlan plan_;
  std::vector<GridShape> grids_;
  std::optional<double> device_time_ms_;
};

}  // namespace lidarq::vk
