// The device projection (point_projection.hpp): two submissions a frame. The first uploads
// the points and classifies them (project_points); between the two the host decides the few
// points the shader left (exact_pixel, the definition); the second inserts those
// (project_insert), picks each pixel's winner (project_winner) and writes the image
// (project_image), then, in the scorer, goes on to the scoring passes.

#include "vulkan/point_projection.hpp"

#include <algorithm>
#include <cstring>
#include <utility>

#include <fmt/format.h>

#include "core/project_points.hpp"
#include "vulkan/frame_plan.hpp"
#include "vulkan/shader_registry.hpp"

namespace lidarq::vk {
namespace {

constexpr VkDeviceSize kGrowthStep = 64 * 1024;
constexpr uint64_t kFenceTimeoutNs = 120'000'000'000ull;
constexpr VkDeviceSize kPointBytes = 4 * sizeof(float);  // x, y, z, intensity

// Bytes rounded up to the growth step (at least one step: no buffer is ever empty).
VkDeviceSize grown(VkDeviceSize bytes) {
  return std::max<VkDeviceSize>(1, (bytes + kGrowthStep - 1) / kGrowthStep) * kGrowthStep;
}

// Makes `target` hold `bytes` with `make`, flagging `stale` and counting the allocation.
template <class B, class Make>
Status grow(B& target, VkDeviceSize bytes, bool& stale, int& allocations, Make make) {
  if (target.size() >= bytes && target.size() > 0) return {};
  target = B();  // the old one goes before its successor is allocated
  auto b = make(grown(bytes));
  if (!b) return b.error();
  target = std::move(b).value();
  stale = true;
  ++allocations;
  return {};
}

}  // namespace

Status check_device_projection(const PointCloud& cloud, const ImageGeometry& geometry,
                               const DeviceInfo& device) {
  if (!device.shader_float64)
    return fail(Errc::unsupported,
                fmt::format("device projection: {} has no shaderFloat64", device.name));
  const uint64_t points = cloud.size();
  const uint64_t largest = std::max<uint64_t>(points * kPointBytes,
                                              static_cast<uint64_t>(geometry.pixels()) * 8);
  if (points >= (uint64_t{1} << 31) || largest > device.max_storage_buffer_range)
    return fail(Errc::unsupported,
                fmt::format("device projection: a cloud of {} points needs a {}-byte storage "
                            "buffer; {} allows {}",
                            points, largest, device.name, device.max_storage_buffer_range));
  return {};
}

Result<DeviceProjection> DeviceProjection::create(const Device& device, int slots,
                                                  bool force_staging) {
  DeviceProjection p;
  p.device_ = &device;
  p.force_staging_ = force_staging;
  const VkDevice dev = device.get();
  auto set_layout = DescriptorSetLayout::create(dev, shader::kProjBindingCount);
  if (!set_layout) return set_layout.error();
  p.set_layout_ = std::move(set_layout).value();
  auto layout = PipelineLayout::create(dev, p.set_layout_.get(), sizeof(shader::ProjectConstants));
  if (!layout) return layout.error();
  p.layout_ = std::move(layout).value();
  for (int k = 0; k < 4; ++k) {
    const auto kernel = static_cast<ProjectionKernel>(k);
    auto module = ShaderModule::create(dev, spirv(kernel));
    if (!module) return module.error().with_context(to_string(kernel));
    p.modules_[k] = std::move(module).value();
    auto pipeline = Pipeline::create(dev, p.layout_.get(), p.modules_[k].get(),
                                     shader::kSpecWorkgroupSize, shader::kProjectWorkgroupSize);
    if (!pipeline) return pipeline.error().with_context(to_string(kernel));
    p.pipelines_[k] = std::move(pipeline).value();
  }
  const auto n = static_cast<uint32_t>(slots);
  auto pool = DescriptorPool::create(dev, n, n * shader::kProjBindingCount);
  if (!pool) return pool.error();
  p.descriptors_ = std::move(pool).value();
  auto commands = CommandPool::create(dev, device.queue_family());
  if (!commands) return commands.error();
  p.commands_ = std::move(commands).value();
  p.slots_.resize(static_cast<std::size_t>(slots));
  for (Slot& s : p.slots_) {
    auto set = p.descriptors_.allocate(p.set_layout_.get());
    if (!set) return set.error();
    s.set = *set;
    auto cmd = p.commands_.allocate();
    if (!cmd) return cmd.error();
    s.cmd = *cmd;
    auto fence = Fence::create(dev);
    if (!fence) return fence.error();
    s.fence = std::move(fence).value();
  }
  return p;
}

Status DeviceProjection::reserve(Slot& s, std::size_t points, std::size_t pixels,
                                 std::size_t edges, int& allocations) {
  const Device& d = *device_;
  auto device_buffer = [&](VkDeviceSize size) { return make_device_buffer(d, size); };
  auto mapped_buffer = [&](VkDeviceSize size) { return make_mapped_buffer(d, size); };
  auto upload_buffer = [&](VkDeviceSize size) {
    return HostBuffer::create(d, size, HostAccess::write, force_staging_);
  };
  bool& stale = s.stale;
  LIDARQ_TRY(grow(s.points, points * kPointBytes, stale, allocations, upload_buffer));
  LIDARQ_TRY(grow(s.codes, points * 4, stale, allocations, device_buffer));
  LIDARQ_TRY(grow(s.ranges, points * 4, stale, allocations, device_buffer));
  LIDARQ_TRY(grow(s.best, pixels * 4, stale, allocations, device_buffer));
  LIDARQ_TRY(grow(s.winner, pixels * 4, stale, allocations, device_buffer));
  LIDARQ_TRY(grow(s.image, pixels * 8, stale, allocations, device_buffer));
  LIDARQ_TRY(grow(s.feedback, (shader::kFeedbackHeader + points) * 4, stale, allocations,
                  mapped_buffer));
  // Every point could be the host's (a cloud of edge points): a uvec4 each.
  LIDARQ_TRY(grow(s.resolved, points * 16, stale, allocations, mapped_buffer));
  LIDARQ_TRY(grow(s.edges, edges * 8, stale, allocations, mapped_buffer));
  if (!s.stale) return {};
  const std::array<VkBuffer, shader::kProjBindingCount> buffers = {
      s.points.device_buffer(), s.codes.get(), s.ranges.get(), s.best.get(), s.winner.get(),
      s.image.get(), s.feedback.get(), s.resolved.get(), s.edges.get()};
  std::array<VkDescriptorBufferInfo, shader::kProjBindingCount> infos{};
  std::array<VkWriteDescriptorSet, shader::kProjBindingCount> writes{};
  for (uint32_t i = 0; i < shader::kProjBindingCount; ++i) {
    infos[i] = {buffers[i], 0, VK_WHOLE_SIZE};
    writes[i] = {};
    writes[i].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    writes[i].dstSet = s.set;
    writes[i].dstBinding = i;
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[i].pBufferInfo = &infos[i];
  }
  vkUpdateDescriptorSets(d.get(), shader::kProjBindingCount, writes.data(), 0, nullptr);
  s.stale = false;
  return {};
}

void DeviceProjection::dispatch(VkCommandBuffer cmd, int kernel, const Slot& s,
                                uint64_t invocations) const {
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipelines_[kernel].get());
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout_.get(), 0, 1, &s.set, 0,
                          nullptr);
  vkCmdPushConstants(cmd, layout_.get(), VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(s.constants),
                     &s.constants);
  const GroupCount count =
      fold_groups(std::max<uint64_t>(1, ceil_div(invocations, shader::kProjectWorkgroupSize)),
                  device_->info());
  vkCmdDispatch(cmd, count.x, count.y, 1);
}

Status DeviceProjection::submit_and_wait(Slot& s) const {
  const VkDevice dev = device_->get();
  const VkFence fence = s.fence.get();
  LIDARQ_TRY(check(vkResetFences(dev, 1, &fence), "vkResetFences"));
  VkSubmitInfo submit{};
  submit.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &s.cmd;
  LIDARQ_TRY(check(vkQueueSubmit(device_->queue(), 1, &submit, fence), "vkQueueSubmit"));
  const VkResult waited = vkWaitForFences(dev, 1, &fence, VK_TRUE, kFenceTimeoutNs);
  if (waited == VK_TIMEOUT)
    return fail(Errc::device_lost,
                "vkWaitForFences: the device did not finish a projection within 120 s; "
                "treating it as lost",
                VK_TIMEOUT);
  return check(waited, "vkWaitForFences");
}

namespace {

Status begin(VkCommandBuffer cmd) {
  LIDARQ_TRY(check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer"));
  VkCommandBufferBeginInfo info{};
  info.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
  info.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  return check(vkBeginCommandBuffer(cmd, &info), "vkBeginCommandBuffer");
}

}  // namespace

Status DeviceProjection::classify(int slot, const PointCloud& cloud,
                                  const ImageGeometry& geometry, int& allocations) {
  Slot& s = slots_[static_cast<std::size_t>(slot)];
  const std::size_t n = cloud.size();
  const auto pixels = static_cast<std::size_t>(geometry.pixels());
  // The host fast path's edges (fast_projection.cpp): halfway between adjacent beams.
  const auto& table = geometry.row_elevation_deg;
  const std::size_t edges = table.size() > 1 ? table.size() - 1 : 0;
  LIDARQ_TRY(reserve(s, n, pixels, std::max<std::size_t>(edges, 1), allocations));

  auto* points = static_cast<float*>(s.points.host());
  const bool has_intensity = cloud.intensity.size() == n;
  if (n > 0) {  // an empty cloud's vectors may have no storage: memcpy from null is undefined
    std::memcpy(points, cloud.x.data(), n * sizeof(float));
    std::memcpy(points + n, cloud.y.data(), n * sizeof(float));
    std::memcpy(points + 2 * n, cloud.z.data(), n * sizeof(float));
    if (has_intensity) std::memcpy(points + 3 * n, cloud.intensity.data(), n * sizeof(float));
  }
  LIDARQ_TRY(s.points.flush());
  auto* edge = static_cast<double*>(s.edges.mapped());
  for (std::size_t u = 1; u < table.size(); ++u) edge[u - 1] = (table[u - 1] + table[u]) / 2;
  s.uploaded = (has_intensity ? 4 : 3) * n * sizeof(float) + edges * sizeof(double);

  shader::ProjectConstants& c = s.constants;
  c = {};
  c.el_max = geometry.el_max_deg;
  c.el_min = geometry.el_min_deg;
  c.az_min = geometry.az_min_deg;
  c.az_max = geometry.az_max_deg;
  c.margin_deg = LIDARQ_DEVICE_ANGLE_MARGIN_DEG;
  // As FastProjection: the double arithmetic after the angle adds ~1e-13 of a pixel.
  c.col_scale = geometry.cols / (geometry.az_max_deg - geometry.az_min_deg);
  c.col_margin = c.margin_deg * c.col_scale + 1e-9;
  c.row_scale = geometry.rows / (geometry.el_max_deg - geometry.el_min_deg);
  c.row_margin = c.margin_deg * c.row_scale + 1e-9;
  c.points = static_cast<uint32_t>(n);
  c.rows = static_cast<uint32_t>(geometry.rows);
  c.cols = static_cast<uint32_t>(geometry.cols);
  c.full_circle = geometry.full_circle() ? 1u : 0u;
  c.row_mode = table.empty() ? shader::kRowsUniform
               : edges == 0  ? shader::kRowsOne
                             : shader::kRowsTable;
  c.edges = static_cast<uint32_t>(edges);
  c.has_intensity = has_intensity ? 1u : 0u;

  const VkCommandBuffer cmd = s.cmd;
  LIDARQ_TRY(begin(cmd));
  // The slot's last frame (read by its scoring submission) is done before anything is reset.
  memory_barrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT,
                 VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                     VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT,
                 VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
  vkCmdFillBuffer(cmd, s.feedback.get(), 0, shader::kFeedbackHeader * 4, 0);
  vkCmdFillBuffer(cmd, s.best.get(), 0, pixels * 4, 0xffffffffu);
  vkCmdFillBuffer(cmd, s.winner.get(), 0, pixels * 4, 0xffffffffu);
  if (s.points.staged() && n > 0) {  // a copy of no bytes is invalid
    const VkBufferCopy region{0, 0, n * kPointBytes};
    vkCmdCopyBuffer(cmd, s.points.staging()->get(), s.points.device_buffer(), 1, &region);
  }
  memory_barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                 VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                 VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
  dispatch(cmd, 0, s, n);
  memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                 VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
  LIDARQ_TRY(check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer"));
  LIDARQ_TRY(submit_and_wait(s));

  // The points the shader left: by the definition, as the host's own exact recomputation.
  const auto* feedback = static_cast<const uint32_t*>(s.feedback.mapped());
  s.unsure = feedback[shader::kFeedbackUnsure];
  auto* out = static_cast<uint32_t*>(s.resolved.mapped());
  auto row_of = [&](std::size_t, double el) { return detail::row_of_elevation(el, geometry); };
  s.host_counts = {};
  for (uint32_t j = 0; j < s.unsure; ++j) {
    const uint32_t i = feedback[shader::kFeedbackHeader + j];
    const detail::PointPixel px = detail::exact_pixel(cloud, i, geometry, row_of);
    uint32_t bits;
    std::memcpy(&bits, &px.range, sizeof(bits));
    out[4 * j] = i;
    out[4 * j + 1] = static_cast<uint32_t>(px.code);
    out[4 * j + 2] = bits;
    out[4 * j + 3] = 0;
    if (px.code == detail::kInvalid) ++s.host_counts.invalid;
    else if (px.code == detail::kOutOfFov) ++s.host_counts.out_of_fov;
    else ++s.host_counts.points_used;
  }
  c.resolved = s.unsure;
  s.uploaded += uint64_t{s.unsure} * 16;
  return {};
}

void DeviceProjection::record_image(int slot, VkCommandBuffer cmd) const {
  const Slot& s = slots_[static_cast<std::size_t>(slot)];
  // The classifying submission's writes (and the host's decisions, visible by the submit).
  memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                 VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                 VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
  const auto between = [&] {
    memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                   VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                   VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
  };
  if (s.unsure > 0) {
    dispatch(cmd, 1, s, s.unsure);
    between();
  }
  dispatch(cmd, 2, s, s.constants.points);
  between();
  dispatch(cmd, 3, s, uint64_t{s.constants.rows} * s.constants.cols);
  memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                 VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT |
                     VK_PIPELINE_STAGE_HOST_BIT,
                 VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_HOST_READ_BIT);
}

void DeviceProjection::record_copy_image(int slot, VkCommandBuffer cmd, VkBuffer dst) const {
  const Slot& s = slots_[static_cast<std::size_t>(slot)];
  // After any earlier copy into dst (a staged upload) and the image's writes.
  memory_barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                 VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_SHADER_WRITE_BIT,
                 VK_PIPELINE_STAGE_TRANSFER_BIT,
                 VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT);
  const VkBufferCopy region{0, 0, uint64_t{s.constants.rows} * s.constants.cols * 8};
  vkCmdCopyBuffer(cmd, s.image.get(), dst, 1, &region);
  memory_barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                 VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                 VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_TRANSFER_READ_BIT);
}

Status DeviceProjection::reserve_readback(int slot, std::size_t pixels, int& allocations) {
  Slot& s = slots_[static_cast<std::size_t>(slot)];
  if (s.readback.size() >= pixels * 8) return {};
  s.readback = HostBuffer();
  auto b = HostBuffer::create(*device_, grown(pixels * 8), HostAccess::read, force_staging_);
  if (!b) return b.error();
  s.readback = std::move(b).value();
  ++allocations;
  return {};
}

void DeviceProjection::record_readback(int slot, VkCommandBuffer cmd) const {
  const Slot& s = slots_[static_cast<std::size_t>(slot)];
  record_copy_image(slot, cmd, s.readback.device_buffer());
  if (s.readback.staged()) {
    const VkBufferCopy region{0, 0, uint64_t{s.constants.rows} * s.constants.cols * 8};
    vkCmdCopyBuffer(cmd, s.readback.device_buffer(), s.readback.staging()->get(), 1, &region);
  }
  memory_barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                 VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
}

Status DeviceProjection::read_image(int slot, const ImageGeometry& geometry,
                                    RangeImage& out) const {
  const Slot& s = slots_[static_cast<std::size_t>(slot)];
  LIDARQ_TRY(s.readback.invalidate());
  const auto pixels = static_cast<std::size_t>(geometry.pixels());
  const auto* image = static_cast<const float*>(s.readback.host());
  out.geometry = geometry;
  out.range.resize(pixels);
  out.intensity.resize(pixels);
  std::memcpy(out.range.data(), image, pixels * sizeof(float));
  std::memcpy(out.intensity.data(), image + pixels, pixels * sizeof(float));
  return {};
}

Status DeviceProjection::project(int slot, const PointCloud& cloud,
                                 const ImageGeometry& geometry, RangeImage& out,
                                 int& allocations) {
  LIDARQ_TRY(check_device_projection(cloud, geometry, device_->info()));
  LIDARQ_TRY(classify(slot, cloud, geometry, allocations));
  Slot& s = slots_[static_cast<std::size_t>(slot)];
  LIDARQ_TRY(reserve_readback(slot, static_cast<std::size_t>(geometry.pixels()), allocations));
  const VkCommandBuffer cmd = s.cmd;
  LIDARQ_TRY(begin(cmd));
  record_image(slot, cmd);
  record_readback(slot, cmd);
  LIDARQ_TRY(check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer"));
  LIDARQ_TRY(submit_and_wait(s));
  return read_image(slot, geometry, out);
}

ProjectionStats DeviceProjection::stats(int slot) const {
  const Slot& s = slots_[static_cast<std::size_t>(slot)];
  const auto* feedback = static_cast<const uint32_t*>(s.feedback.mapped());
  ProjectionStats out = s.host_counts;
  out.points_in = s.constants.points;
  out.points_used += feedback[shader::kFeedbackUsed];
  out.out_of_fov += feedback[shader::kFeedbackOutOfFov];
  out.invalid += feedback[shader::kFeedbackInvalid];
  out.pixels_filled = feedback[shader::kFeedbackFilled];
  return out;
}

uint64_t DeviceProjection::upload_bytes(int slot) const {
  return slots_[static_cast<std::size_t>(slot)].uploaded;
}

}  // namespace lidarq::vk
