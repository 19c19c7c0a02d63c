// One submission's buffers, descriptor set, command buffer and fence (submission_slot.hpp).

#include "vulkan/submission_slot.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <utility>

#include "shader_config.h"

namespace lidarq::vk {
namespace {

// Buffers grow in steps of this, so frames of nearly the same size share an allocation.
constexpr VkDeviceSize kGrowthStep = 64 * 1024;

// Bounded: a device that never signals must not hang a safety monitor. Far longer than any
// frame takes even on lavapipe, so reaching it means the device is gone.
constexpr uint64_t kFenceTimeoutNs = 120'000'000'000ull;

// Makes sure a buffer holds `bytes`, calling `make` with the new size when it does not.
template <class Make>
Status grow(VkDeviceSize current, VkDeviceSize bytes, VkDeviceSize limit, bool& replaced,
            int& allocations, Make make) {
  if (bytes <= current) return {};
  const VkDeviceSize size = std::min(((bytes + kGrowthStep - 1) / kGrowthStep) * kGrowthStep,
                                     std::max(limit, bytes));
  LIDARQ_TRY(make(size));
  ++allocations;
  replaced = true;
  return {};
}

}  // namespace

Result<SubmissionSlot> SubmissionSlot::create(const Device& device, const CommandPool& commands,
                                              const DescriptorPool& descriptors,
                                              VkDescriptorSetLayout layout,
                                              VkQueryPool timestamps, uint32_t query,
                                              bool force_staging) {
  SubmissionSlot slot;
  slot.device_ = device.get();
  slot.owner_ = &device;
  slot.force_staging_ = force_staging;
  auto set = descriptors.allocate(layout);
  if (!set) return set.error();
  slot.set_ = *set;
  auto cmd = commands.allocate();
  if (!cmd) return cmd.error();
  slot.cmd_ = *cmd;
  auto fence = Fence::create(device.get());
  if (!fence) return fence.error();
  slot.fence_ = std::move(fence).value();
  slot.timestamps_ = timestamps;
  slot.query_ = query;
  return slot;
}

Status SubmissionSlot::reserve(const vk::FramePlan& plan, int& allocations) {
  const Device& device = *owner_;
  const VkDeviceSize limit = device.info().max_storage_buffer_range;
  auto host_buffer = [&](HostBuffer& target, HostAccess access) {
    return [&, access](VkDeviceSize size) -> Status {
      target = HostBuffer();  // free the old one before allocating its successor
      auto b = HostBuffer::create(device, size, access, force_staging_);
      if (!b) return b.error();
      target = std::move(b).value();
      return {};
    };
  };
  auto device_buffer = [&](Buffer& target) {
    return [&](VkDeviceSize size) -> Status {
      target = Buffer();
      auto b = make_device_buffer(device, size);
      if (!b) return b.error();
      target = std::move(b).value();
      return {};
    };
  };
  bool& stale = descriptors_stale_;
  // Whole R32G32B32A32 texels (the quad view), so rounded up to 16 bytes.
  LIDARQ_TRY(grow(inputs_.size(), (plan.input_floats + 3) / 4 * 16, limit, stale, allocations,
                  host_buffer(inputs_, HostAccess::write)));
  LIDARQ_TRY(grow(stats_.size(), plan.stats_bytes, limit, stale, allocations,
                  device_buffer(stats_)));
  LIDARQ_TRY(grow(partials_.size(), plan.partials_bytes, limit, stale, allocations,
                  device_buffer(partials_)));
  LIDARQ_TRY(grow(results_.size(), plan.results_bytes, limit, stale, allocations,
                  host_buffer(results_, HostAccess::read)));
  LIDARQ_TRY(grow(frames_.size(), plan.frames_bytes, limit, stale, allocations,
                  host_buffer(frames_, HostAccess::read)));
  if (!stale) return {};
  const std::array<std::pair<uint32_t, VkBuffer>, shader::kBindingCount> buffers = {{
      {shader::kBindingInputs, inputs_.device_buffer()},
      {shader::kBindingStats, stats_.get()},
      {shader::kBindingPartials, partials_.get()},
      {shader::kBindingResults, results_.device_buffer()},
      {shader::kBindingFrames, frames_.device_buffer()}}};
  // The texel views cover what the device allows of the inputs; plans whose inputs go beyond
  // it read the storage buffer (FramePlan::texel_inputs).
  const std::array<std::pair<VkFormat, VkDeviceSize>, 2> formats{
      {{VK_FORMAT_R32_SFLOAT, 4}, {VK_FORMAT_R32G32B32A32_SFLOAT, 16}}};
  std::array<VkBufferView, 2> views{};
  std::array<VkWriteDescriptorSet, shader::kBindingCount + 2> writes{};
  for (std::size_t v = 0; v < 2; ++v) {
    const auto [format, bytes] = formats[v];
    const VkDeviceSize texels = std::min<VkDeviceSize>(inputs_.size() / bytes,
                                                       device.info().max_texel_buffer_elements);
    inputs_views_[v] = BufferView();
    auto view = BufferView::create(device_, inputs_.device_buffer(), format, texels * bytes);
    if (!view) return view.error();
    inputs_views_[v] = std::move(view).value();
    views[v] = inputs_views_[v].get();
    VkWriteDescriptorSet& w = writes[shader::kBindingCount + v];
    w = {};
    w.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    w.dstSet = set_;
    w.dstBinding = v == 0 ? shader::kBindingInputTexels : shader::kBindingInputQuads;
    w.descriptorCount = 1;
    w.descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
    w.pTexelBufferView = &views[v];
  }
  std::array<VkDescriptorBufferInfo, shader::kBindingCount> infos{};
  for (uint32_t i = 0; i < shader::kBindingCount; ++i) {
    infos[i] = {buffers[i].second, 0, VK_WHOLE_SIZE};
    writes[i] = {};
    writes[i].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    writes[i].dstSet = set_;
    writes[i].dstBinding = buffers[i].first;
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[i].pBufferInfo = &infos[i];
  }
  vkUpdateDescriptorSets(device_, static_cast<uint32_t>(writes.size()), writes.data(), 0,
                         nullptr);
  stale = false;
  return {};
}

// Every frame's ranges, then every frame's intensities, then the elevation of every row of
// every frame, as the shaders read the stacked image. Only differences of elevations within
// a cell matter, so each row's is stored relative to its cell's top row, subtracted in
// double: small values whose float differences keep their digits (absolute elevations near
// 25 degrees lose ~1e-5 of a 0.4-degree step).
Status SubmissionSlot::upload(std::span<const RangeImage> images, int cell_rows) {
  auto* out = static_cast<float*>(inputs_.host());
  const std::size_t pixels = images[0].range.size(), rows = images[0].geometry.rows;
  const std::size_t frames = images.size();
  for (std::size_t f = 0; f < frames; ++f) {
    const RangeImage& image = images[f];
    std::memcpy(out + f * pixels, image.range.data(), pixels * sizeof(float));
    std::memcpy(out + (frames + f) * pixels, image.intensity.data(), pixels * sizeof(float));
    write_angles(image.geometry, out + 2 * frames * pixels + f * rows, cell_rows);
  }
  return inputs_.flush();
}

void SubmissionSlot::write_angles(const ImageGeometry& g, float* angles, int cell_rows) {
  for (int u = 0; u < g.rows; ++u)
    angles[u] = static_cast<float>(g.row_angle(u) - g.row_angle(u - u % cell_rows));
}

void SubmissionSlot::record_upload(const vk::FramePlan& plan) const {
  if (!inputs_.staged()) return;
  const VkBufferCopy region{0, 0, plan.input_floats * sizeof(float)};
  vkCmdCopyBuffer(cmd_, inputs_.staging()->get(), inputs_.device_buffer(), 1, &region);
  memory_barrier(cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
          VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
}

void SubmissionSlot::record_readback(const vk::FramePlan& plan) const {
  if (!results_.staged()) {
    memory_barrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
            VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    return;
  }
  memory_barrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
          VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
  const VkBufferCopy region{0, 0, plan.results_bytes};
  vkCmdCopyBuffer(cmd_, results_.device_buffer(), results_.staging()->get(), 1, &region);
  const VkBufferCopy frames{0, 0, plan.frames_bytes};
  vkCmdCopyBuffer(cmd_, frames_.device_buffer(), frames_.staging()->get(), 1, &frames);
  memory_barrier(cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
          VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
}

Status SubmissionSlot::begin_commands() {
  LIDARQ_TRY(check(vkResetCommandBuffer(cmd_, 0), "vkResetCommandBuffer"));
  VkCommandBufferBeginInfo begin{};
  begin.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  LIDARQ_TRY(check(vkBeginCommandBuffer(cmd_, &begin), "vkBeginCommandBuffer"));
  if (timestamps_ != VK_NULL_HANDLE) {
    vkCmdResetQueryPool(cmd_, timestamps_, query_, 2);
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps_, query_);
  }
  return {};
}

Status SubmissionSlot::end_commands() {
  if (timestamps_ != VK_NULL_HANDLE)
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timestamps_, query_ + 1);
  return check(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
}

Status SubmissionSlot::submit(const vk::FramePlan& plan, std::span<const RangeImage> images,
                              const RecordKernels& kernels, int& allocations) {
  if (busy_) return fail(Errc::internal, "submit: the slot's last submission is in flight");
  const auto& c = plan.constants;
  LIDARQ_TRY(reserve(plan, allocations));
  LIDARQ_TRY(upload(images, static_cast<int>(c.cell_rows)));
  LIDARQ_TRY(record_and_submit(plan, kernels));
  grids_.clear();
  for (const RangeImage& image : images) grids_.push_back(grid_of(image.rows()));
  return {};
}

Status SubmissionSlot::submit_projected(const vk::FramePlan& plan, const ImageGeometry& geometry,
                                        const RecordKernels& kernels, int& allocations) {
  if (busy_) return fail(Errc::internal, "submit: the slot's last submission is in flight");
  const auto& c = plan.constants;
  LIDARQ_TRY(reserve(plan, allocations));
  // Only the row angles: the kernels copy the ranges and intensities in on the device.
  auto* out = static_cast<float*>(inputs_.host());
  write_angles(geometry, out + c.angle_offset, static_cast<int>(c.cell_rows));
  LIDARQ_TRY(inputs_.flush());
  LIDARQ_TRY(record_and_submit(plan, kernels));
  grids_.assign(1, grid_of(geometry.rows));
  return {};
}

Status SubmissionSlot::record_and_submit(const vk::FramePlan& plan, const RecordKernels& kernels) {
  LIDARQ_TRY(begin_commands());
  record_upload(plan);
  LIDARQ_TRY(kernels(cmd_, set_));
  record_readback(plan);
  LIDARQ_TRY(end_commands());
  plan_ = plan;  // before grid_of, which reads it
  return queue_submit();
}

GridShape SubmissionSlot::grid_of(int rows) const {
  const auto& c = plan_.constants;
  return GridShape{rows / static_cast<int>(c.cell_rows), static_cast<int>(c.grid_cols),
                   static_cast<int>(c.cell_rows), static_cast<int>(c.cell_cols)};
}

Status SubmissionSlot::submit_probe(const RecordKernels& kernels) {
  if (busy_) return fail(Errc::internal, "submit: the slot's last submission is in flight");
  LIDARQ_TRY(begin_commands());
  LIDARQ_TRY(kernels(cmd_, set_));
  LIDARQ_TRY(end_commands());
  return queue_submit();
}

Status SubmissionSlot::queue_submit() {
  const Device& device = *owner_;
  const VkFence fence = fence_.get();
  LIDARQ_TRY(check(vkResetFences(device_, 1, &fence), "vkResetFences"));
  VkSubmitInfo submit{};
  submit.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &cmd_;
  LIDARQ_TRY(check(vkQueueSubmit(device.queue(), 1, &submit, fence), "vkQueueSubmit"));
  busy_ = true;
  return {};
}

Status SubmissionSlot::wait() {
  const Device& device = *owner_;
  const VkFence fence = fence_.get();
  const VkResult waited = vkWaitForFences(device_, 1, &fence, VK_TRUE, kFenceTimeoutNs);
  if (waited == VK_TIMEOUT)
    return fail(Errc::device_lost,
                "vkWaitForFences: the device did not finish a frame within 120 s; treating it "
                "as lost",
                VK_TIMEOUT);
  Status status = check(waited, "vkWaitForFences");
  // A lost device may still hold the submission: the slot stays busy, never to be reset or
  // re-recorded (the scorer refuses every frame then, and its teardown waits for the device).
  if (!status && status.error().code == Errc::device_lost) return status;
  busy_ = false;
  LIDARQ_TRY(status);
  LIDARQ_TRY(results_.invalidate());
  LIDARQ_TRY(frames_.invalidate());
  device_time_ms_.reset();
  if (timestamps_ == VK_NULL_HANDLE) return {};
  std::array<uint64_t, 2> ticks{};
  LIDARQ_TRY(check(vkGetQueryPoolResults(device_, timestamps_, query_, 2, sizeof(ticks),
                                         ticks.data(), sizeof(uint64_t),
                                         VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
                   "vkGetQueryPoolResults"));
  const uint32_t bits = device.timestamp_valid_bits();
  const uint64_t mask = bits >= 64 ? ~uint64_t{0} : (uint64_t{1} << bits) - 1;
  const uint64_t elapsed = (ticks[1] - ticks[0]) & mask;
  device_time_ms_ = static_cast<double>(elapsed) * device.info().timestamp_period * 1e-6;
  return {};
}

FrameScore SubmissionSlot::read_back(uint32_t f) const {
  FrameScore out;
  read_back(f, out);
  return out;
}

void SubmissionSlot::read_back(uint32_t f, FrameScore& out) const {
  shader::FrameResult frame;
  std::memcpy(&frame, static_cast<const unsigned char*>(frames_.host()) + f * sizeof(frame),
              sizeof(frame));
  const std::size_t count = plan_.constants.frame_cells;
  const auto* cells = static_cast<const shader::CellResult*>(results_.host()) + f * count;

  out.grid = grids_[f];
  out.score.reset();
  out.n.resize(count);
  out.moran.resize(count);
  out.multiplier.resize(count);
  out.mean_intensity.resize(count);
  for (std::size_t c = 0; c < count; ++c) {
    out.n[c] = static_cast<int32_t>(cells[c].n);
    out.moran[c] = cells[c].moran;
    out.multiplier[c] = cells[c].multiplier;
    out.mean_intensity[c] = cells[c].mean_intensity;
  }
  // finish_frame's rules, with the sum and the division done on the device.
  out.cells_occupied = static_cast<int>(frame.cells_occupied);
  if (frame.cells_occupied == 0) {
    out.status = FrameStatus::no_returns;
  } else if (frame.non_finite != 0) {
    out.status = FrameStatus::non_finite;
  } else {
    out.status = FrameStatus::ok;
    out.score = frame.score;
  }
}

}  // namespace lidarq::vk
