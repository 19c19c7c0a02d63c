// The Vulkan scorer: four compute passes in one command buffer per submission of one frame or a
// batch of frames (shaders/README.md), buffers kept across submissions and grown only when a
// larger one arrives.

#include "vulkan/vulkan_scorer.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "core/image_checks.hpp"
#include "vulkan/buffer.hpp"
#include "vulkan/frame_plan.hpp"
#include "vulkan/handles.hpp"
#include "vulkan/shader_registry.hpp"

namespace lidarq {
namespace {

using vk::check;

// Buffers grow in steps of this, so frames of nearly the same size share an allocation.
constexpr VkDeviceSize kGrowthStep = 64 * 1024;

// The float counters of the shaders are exact below 2^24.
constexpr uint64_t kMaxPixels = uint64_t{1} << 24;

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

// Frames that one submission can score together: one stacked image needs the same grid and
// the same column spacing (a push constant); row angles travel per frame.
bool stackable(const ImageGeometry& x, const ImageGeometry& y) {
  return x.rows == y.rows && x.cols == y.cols &&
         static_cast<float>(x.delta_az()) == static_cast<float>(y.delta_az());
}

void barrier(VkCommandBuffer cmd, VkPipelineStageFlags src_stage, VkAccessFlags src_access,
             VkPipelineStageFlags dst_stage, VkAccessFlags dst_access) {
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, src_access, dst_access};
  vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 1, &b, 0, nullptr, 0, nullptr);
}

void compute_to_compute(VkCommandBuffer cmd) {
  barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
          VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
          VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
}

class VulkanScorerImpl final : public VulkanScorer {
 public:
  ~VulkanScorerImpl() override {
    if (device_.get() != VK_NULL_HANDLE) vkDeviceWaitIdle(device_.get());
  }

  Status init(const ScorerOptions& options, const VulkanTuning& tuning) {
    tuning_ = tuning;
    preferred_ = tuning.force_workgroup_kernels ? vk::PairKernel::pixels : vk::PairKernel::tiled;
    auto instance = vk::Instance::create(options.validation);
    if (!instance) return instance.error();
    instance_ = std::move(instance).value();

    auto physical = instance_.physical_devices();
    if (!physical) return physical.error();
    std::vector<DeviceInfo> infos;
    for (std::size_t i = 0; i < physical->size(); ++i)
      infos.push_back(vk::describe((*physical)[i], static_cast<int>(i)));
    auto selection = select_device(infos, device_selector(options.device));
    if (!selection) return selection.error();
    reasons_ = selection->reasons;
    auto device = vk::Device::create((*physical)[selection->index], infos[selection->index]);
    if (!device) return device.error();
    device_ = std::move(device).value();
    const VkDevice dev = device_.get();
    max_workgroup_size_ = vk::max_workgroup_size(device_.info());
    reduction_ = device_.info().subgroup_arithmetic() && !tuning.force_shared_reduction
                     ? vk::Reduction::subgroup
                     : vk::Reduction::shared;

    auto set_layout = vk::DescriptorSetLayout::create(dev, shader::kBindingCount);
    if (!set_layout) return set_layout.error();
    set_layout_ = std::move(set_layout).value();
    auto layout = vk::PipelineLayout::create(dev, set_layout_.get(),
                                             sizeof(shader::FrameConstants));
    if (!layout) return layout.error();
    pipeline_layout_ = std::move(layout).value();
    for (int k = 0; k < vk::kKernelCount; ++k) {
      auto module = vk::ShaderModule::create(dev, vk::spirv(static_cast<vk::Kernel>(k), reduction_));
      if (!module) return module.error().with_context(to_string(static_cast<vk::Kernel>(k)));
      modules_[k] = std::move(module).value();
    }

    auto pool = vk::DescriptorPool::create(dev, 1, shader::kBindingCount);
    if (!pool) return pool.error();
    descriptor_pool_ = std::move(pool).value();
    auto set = descriptor_pool_.allocate(set_layout_.get());
    if (!set) return set.error();
    set_ = *set;

    auto commands = vk::CommandPool::create(dev, device_.queue_family());
    if (!commands) return commands.error();
    command_pool_ = std::move(commands).value();
    auto cmd = command_pool_.allocate();
    if (!cmd) return cmd.error();
    cmd_ = *cmd;
    auto fence = vk::Fence::create(dev);
    if (!fence) return fence.error();
    fence_ = std::move(fence).value();
    if (device_.info().timestamps) {
      auto queries = vk::QueryPool::create_timestamps(dev, 2);
      if (!queries) return queries.error();
      timestamps_ = std::move(queries).value();
    }
    return {};
  }

  Result<FrameScore> score(const RangeImage& image, const MetricConfig& config) override {
    auto one = score_batch(std::span<const RangeImage>(&image, 1), config);
    if (!one) return one.error();
    return std::move(one->front());
  }

  // Runs of stackable frames go out as one submission each (at most kMaxBatchFrames frames and
  // what the buffers allow), so a batch of one sensor's frames costs one submit and one wait.
  Result<std::vector<FrameScore>> score_batch(std::span<const RangeImage> images,
                                              const MetricConfig& config) override {
    if (lost_) return fail(Errc::device_lost, "the Vulkan device was lost; create a new scorer");
    for (const RangeImage& image : images) LIDARQ_TRY(check_image(image, config));
    std::vector<FrameScore> out;
    out.reserve(images.size());
    std::size_t begin = 0;
    while (begin < images.size()) {
      const ImageGeometry& g = images[begin].geometry;
      const std::size_t room = frames_per_submission(g, config);
      std::size_t end = begin + 1;
      while (end < images.size() && end - begin < room && stackable(images[end].geometry, g)) ++end;
      const vk::FramePlan plan = vk::plan_frame(g, config, device_.info(),
                                                static_cast<uint32_t>(end - begin), preferred_);
      LIDARQ_TRY(check_limits(g, plan));
      Status status = run(images.subspan(begin, end - begin), plan, out);
      if (!status && status.error().code == Errc::device_lost) lost_ = true;
      LIDARQ_TRY(status);
      begin = end;
    }
    return out;
  }

  Result<double> empty_submission_ms() override {
    const auto start = std::chrono::steady_clock::now();
    LIDARQ_TRY(begin_commands());
    auto p = pipeline(vk::Kernel::empty, max_workgroup_size_);
    if (!p) return p.error();
    vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, *p);
    vkCmdDispatch(cmd_, 1, 1, 1);
    barrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
            VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    LIDARQ_TRY(end_commands());
    LIDARQ_TRY(submit_and_wait());
    return ms_since(start);
  }

  std::string backend() const override { return "vulkan"; }
  std::string device() const override { return device_.info().name; }
  const DeviceInfo& device_info() const override { return device_.info(); }
  const std::vector<std::string>& selection_reasons() const override { return reasons_; }
  std::optional<double> last_device_time_ms() const override { return last_time_ms_; }
  bool uses_subgroups() const override { return reduction_ == vk::Reduction::subgroup; }
  int buffer_allocations() const override { return allocations_; }
  TransferBytes last_transfer_bytes() const override { return last_transfer_; }
  double pipeline_creation_ms() const override { return pipeline_ms_; }

 private:
  // The most frames of `g` one submission takes: kMaxBatchFrames, within the pixel count the
  // shaders count exactly and the device's largest storage buffer (at least one frame, whose
  // own limits check_limits reports).
  std::size_t frames_per_submission(const ImageGeometry& g, const MetricConfig& config) const {
    const vk::FramePlan one = vk::plan_frame(g, config, device_.info(), 1, preferred_);
    const uint64_t largest = std::max<uint64_t>({one.input_floats * sizeof(float), one.stats_bytes,
                                                 one.partials_bytes, one.results_bytes, 1});
    const uint64_t pixels = std::max<uint64_t>(static_cast<uint64_t>(g.pixels()), 1);
    const uint64_t room = std::min<uint64_t>({shader::kMaxBatchFrames, kMaxPixels / pixels,
                                              device_.info().max_storage_buffer_range / largest});
    return static_cast<std::size_t>(std::max<uint64_t>(room, 1));
  }

  Status check_limits(const ImageGeometry& g, const vk::FramePlan& plan) const {
    const DeviceInfo& d = device_.info();
    if (static_cast<uint64_t>(g.pixels()) * plan.frames > kMaxPixels)
      return fail(Errc::unsupported, fmt::format("a {}x{} image is beyond the {} pixels the "
                                                 "Vulkan scorer counts exactly",
                                                 g.rows, g.cols, kMaxPixels));
    const uint64_t largest = std::max<uint64_t>({plan.input_floats * sizeof(float), plan.stats_bytes,
                                       plan.partials_bytes, plan.results_bytes, plan.frames_bytes});
    if (largest > d.max_storage_buffer_range)
      return fail(Errc::unsupported,
                  fmt::format("the frame needs a {}-byte storage buffer; {} allows {}", largest,
                              d.name, d.max_storage_buffer_range));
    const uint64_t max_groups = uint64_t{d.max_workgroup_count[0]} * d.max_workgroup_count[1];
    if (plan.pair_groups > max_groups)
      return fail(Errc::unsupported, fmt::format("{} workgroups exceed {}'s dispatch limits",
                                                 plan.pair_groups, d.name));
    return {};
  }

  // Makes sure a buffer holds `bytes`, replacing it (and the descriptor set) when it does not.
  template <class Make>
  Status reserve(VkDeviceSize current, VkDeviceSize bytes, Make make) {
    if (bytes <= current) return {};
    const VkDeviceSize limit = device_.info().max_storage_buffer_range;
    const VkDeviceSize size = std::min(((bytes + kGrowthStep - 1) / kGrowthStep) * kGrowthStep,
                                       std::max(limit, bytes));
    LIDARQ_TRY(make(size));
    ++allocations_;
    descriptors_stale_ = true;
    return {};
  }

  Status reserve_buffers(const vk::FramePlan& plan) {
    auto host_buffer = [this](vk::HostBuffer& target, vk::HostAccess access) {
      return [this, &target, access](VkDeviceSize size) -> Status {
        target = vk::HostBuffer();  // free the old one before allocating its successor
        auto b = vk::HostBuffer::create(device_, size, access, tuning_.force_staging);
        if (!b) return b.error();
        target = std::move(b).value();
        return {};
      };
    };
    auto device_buffer = [this](vk::Buffer& target) {
      return [this, &target](VkDeviceSize size) -> Status {
        target = vk::Buffer();
        auto b = vk::make_device_buffer(device_, size);
        if (!b) return b.error();
        target = std::move(b).value();
        return {};
      };
    };
    LIDARQ_TRY(reserve(inputs_.size(), plan.input_floats * sizeof(float),
                       host_buffer(inputs_, vk::HostAccess::write)));
    LIDARQ_TRY(reserve(stats_.size(), plan.stats_bytes, device_buffer(stats_)));
    LIDARQ_TRY(reserve(partials_.size(), plan.partials_bytes, device_buffer(partials_)));
    LIDARQ_TRY(reserve(results_.size(), plan.results_bytes,
                       host_buffer(results_, vk::HostAccess::read)));
    LIDARQ_TRY(reserve(frames_.size(), plan.frames_bytes,
                       host_buffer(frames_, vk::HostAccess::read)));
    if (descriptors_stale_) {
      const std::array<VkBuffer, shader::kBindingCount> buffers = {
          inputs_.device_buffer(), stats_.get(), partials_.get(), results_.device_buffer(),
          frames_.device_buffer()};
      std::array<VkDescriptorBufferInfo, shader::kBindingCount> infos{};
      std::array<VkWriteDescriptorSet, shader::kBindingCount> writes{};
      for (uint32_t i = 0; i < shader::kBindingCount; ++i) {
        infos[i] = {buffers[i], 0, VK_WHOLE_SIZE};
        writes[i] = {};
        writes[i].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
        writes[i].dstSet = set_;
        writes[i].dstBinding = i;
        writes[i].descriptorCount = 1;
        writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        writes[i].pBufferInfo = &infos[i];
      }
      vkUpdateDescriptorSets(device_.get(), shader::kBindingCount, writes.data(), 0, nullptr);
      descriptors_stale_ = false;
    }
    return {};
  }

  Result<VkPipeline> pipeline(vk::Kernel kernel, uint32_t workgroup) {
    const auto key = std::make_pair(kernel, workgroup);
    auto it = pipelines_.find(key);
    if (it != pipelines_.end()) return it->second.get();
    const auto start = std::chrono::steady_clock::now();
    auto p = vk::Pipeline::create(device_.get(), pipeline_layout_.get(),
                                  modules_[static_cast<int>(kernel)].get(),
                                  shader::kSpecWorkgroupSize, workgroup);
    if (!p) return p.error().with_context(to_string(kernel));
    pipeline_ms_ += ms_since(start);
    const VkPipeline handle = p->get();
    pipelines_.emplace(key, std::move(p).value());
    return handle;
  }

  // Every frame's ranges, then every frame's intensities, then the elevation of every row of
  // every frame, as the shaders read the stacked image. Only differences of elevations within
  // a cell matter, so each row's is stored relative to its cell's top row, subtracted in
  // double: small values whose float differences keep their digits (absolute elevations near
  // 25 degrees lose ~1e-5 of a 0.4-degree step).
  Status upload(std::span<const RangeImage> images, int cell_rows) {
    auto* out = static_cast<float*>(inputs_.host());
    const std::size_t pixels = images[0].range.size(), rows = images[0].geometry.rows;
    const std::size_t frames = images.size();
    for (std::size_t f = 0; f < frames; ++f) {
      const RangeImage& image = images[f];
      std::memcpy(out + f * pixels, image.range.data(), pixels * sizeof(float));
      std::memcpy(out + (frames + f) * pixels, image.intensity.data(), pixels * sizeof(float));
      const ImageGeometry& g = image.geometry;
      float* angles = out + 2 * frames * pixels + f * rows;
      for (int u = 0; u < g.rows; ++u)
        angles[u] = static_cast<float>(g.row_angle(u) - g.row_angle(u - u % cell_rows));
    }
    return inputs_.flush();
  }

  Status dispatch(vk::Kernel kernel, uint32_t workgroup, uint64_t groups) {
    auto p = pipeline(kernel, workgroup);
    if (!p) return p.error();
    vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, *p);
    const vk::GroupCount count = vk::fold_groups(groups, device_.info());
    vkCmdDispatch(cmd_, count.x, count.y, 1);
    return {};
  }

  // Starts the command buffer with the first timestamp.
  Status begin_commands() {
    LIDARQ_TRY(check(vkResetCommandBuffer(cmd_, 0), "vkResetCommandBuffer"));
    VkCommandBufferBeginInfo begin{};
    begin.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    LIDARQ_TRY(check(vkBeginCommandBuffer(cmd_, &begin), "vkBeginCommandBuffer"));
    if (timestamps_.get() != VK_NULL_HANDLE) {
      vkCmdResetQueryPool(cmd_, timestamps_.get(), 0, 2);
      vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps_.get(), 0);
    }
    return {};
  }

  // Ends it with the second timestamp.
  Status end_commands() {
    if (timestamps_.get() != VK_NULL_HANDLE)
      vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timestamps_.get(), 1);
    return check(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
  }

  Status record(const vk::FramePlan& plan) {
    LIDARQ_TRY(begin_commands());
    if (inputs_.staged()) {
      const VkBufferCopy region{0, 0, plan.input_floats * sizeof(float)};
      vkCmdCopyBuffer(cmd_, inputs_.staging()->get(), inputs_.device_buffer(), 1, &region);
      barrier(cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
              VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
    }
    vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_layout_.get(), 0, 1,
                            &set_, 0, nullptr);
    vkCmdPushConstants(cmd_, pipeline_layout_.get(), VK_SHADER_STAGE_COMPUTE_BIT, 0,
                       sizeof(plan.constants), &plan.constants);
    const uint32_t cells = plan.constants.cells;
    const uint64_t lane_groups = vk::ceil_div(cells, plan.lane_workgroup);
    if (plan.lanes)
      LIDARQ_TRY(dispatch(vk::Kernel::cell_stats_lanes, plan.lane_workgroup, lane_groups));
    else
      LIDARQ_TRY(dispatch(vk::Kernel::cell_stats, plan.cell_workgroup, cells));
    compute_to_compute(cmd_);
    if (plan.pair_kernel == vk::PairKernel::tiled)
      LIDARQ_TRY(dispatch(vk::Kernel::cell_pairs_tiled, plan.tiled_workgroup, plan.pair_groups));
    else
      LIDARQ_TRY(dispatch(vk::Kernel::cell_pairs, plan.cell_workgroup, plan.pair_groups));
    compute_to_compute(cmd_);
    if (plan.lanes)
      LIDARQ_TRY(dispatch(vk::Kernel::cell_finish_lanes, plan.lane_workgroup, lane_groups));
    else
      LIDARQ_TRY(dispatch(vk::Kernel::cell_finish, plan.cell_workgroup, cells));
    compute_to_compute(cmd_);
    LIDARQ_TRY(dispatch(vk::Kernel::frame_score, plan.frame_workgroup, plan.frames));
    if (results_.staged()) {
      barrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
              VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
      const VkBufferCopy region{0, 0, plan.results_bytes};
      vkCmdCopyBuffer(cmd_, results_.device_buffer(), results_.staging()->get(), 1, &region);
      const VkBufferCopy frames{0, 0, plan.frames_bytes};
      vkCmdCopyBuffer(cmd_, frames_.device_buffer(), frames_.staging()->get(), 1, &frames);
      barrier(cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
              VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    } else {
      barrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
              VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    }
    return end_commands();
  }

  Status submit_and_wait() {
    const VkFence fence = fence_.get();
    LIDARQ_TRY(check(vkResetFences(device_.get(), 1, &fence), "vkResetFences"));
    VkSubmitInfo submit{};
    submit.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd_;
    LIDARQ_TRY(check(vkQueueSubmit(device_.queue(), 1, &submit, fence), "vkQueueSubmit"));
    // Bounded: a device that never signals must not hang a safety monitor. Far longer than any
    // frame takes even on lavapipe, so reaching it means the device is gone.
    constexpr uint64_t kFenceTimeoutNs = 120'000'000'000ull;
    const VkResult waited = vkWaitForFences(device_.get(), 1, &fence, VK_TRUE, kFenceTimeoutNs);
    if (waited == VK_TIMEOUT)
      return fail(Errc::device_lost,
                  "vkWaitForFences: the device did not finish a frame within 120 s; treating it "
                  "as lost",
                  VK_TIMEOUT);
    LIDARQ_TRY(check(waited, "vkWaitForFences"));
    last_time_ms_.reset();
    if (timestamps_.get() == VK_NULL_HANDLE) return {};
    std::array<uint64_t, 2> ticks{};
    LIDARQ_TRY(check(vkGetQueryPoolResults(device_.get(), timestamps_.get(), 0, 2, sizeof(ticks),
                                           ticks.data(), sizeof(uint64_t),
                                           VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
                     "vkGetQueryPoolResults"));
    const uint32_t bits = device_.timestamp_valid_bits();
    const uint64_t mask = bits >= 64 ? ~uint64_t{0} : (uint64_t{1} << bits) - 1;
    const uint64_t elapsed = (ticks[1] - ticks[0]) & mask;
    last_time_ms_ = static_cast<double>(elapsed) * device_.info().timestamp_period * 1e-6;
    return {};
  }

  // Frame f of the submission, from its cells' and its frame's results.
  FrameScore read_back(const vk::FramePlan& plan, const GridShape& grid, uint32_t f) const {
    shader::FrameResult frame;
    std::memcpy(&frame, static_cast<const unsigned char*>(frames_.host()) + f * sizeof(frame),
                sizeof(frame));
    const std::size_t count = plan.constants.frame_cells;
    const auto* cells = static_cast<const shader::CellResult*>(results_.host()) + f * count;

    FrameScore out;
    out.grid = grid;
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
    return out;
  }

  // Scores `images` (plan.frames of them, stackable) and appends their scores to `out`.
  Status run(std::span<const RangeImage> images, const vk::FramePlan& plan,
             std::vector<FrameScore>& out) {
    LIDARQ_TRY(reserve_buffers(plan));
    LIDARQ_TRY(upload(images, static_cast<int>(plan.constants.cell_rows)));
    LIDARQ_TRY(record(plan));
    LIDARQ_TRY(submit_and_wait());
    last_transfer_ = {plan.input_floats * sizeof(float), plan.results_bytes + plan.frames_bytes};
    LIDARQ_TRY(results_.invalidate());
    LIDARQ_TRY(frames_.invalidate());
    for (uint32_t f = 0; f < plan.frames; ++f)
      out.push_back(read_back(plan, grid_shape_of(images[f], plan), f));
    return {};
  }

  static GridShape grid_shape_of(const RangeImage& image, const vk::FramePlan& plan) {
    const auto& c = plan.constants;
    return GridShape{image.rows() / static_cast<int>(c.cell_rows), static_cast<int>(c.grid_cols),
                     static_cast<int>(c.cell_rows), static_cast<int>(c.cell_cols)};
  }

  VulkanTuning tuning_;
  // Declaration order is teardown order reversed: everything below the device dies first,
  // the instance (and the validation log it keeps alive) last.
  vk::Instance instance_;
  vk::Device device_;
  std::vector<std::string> reasons_;
  vk::Reduction reduction_ = vk::Reduction::shared;
  vk::DescriptorSetLayout set_layout_;
  vk::PipelineLayout pipeline_layout_;
  std::array<vk::ShaderModule, vk::kKernelCount> modules_;
  std::map<std::pair<vk::Kernel, uint32_t>, vk::Pipeline> pipelines_;
  vk::DescriptorPool descriptor_pool_;
  VkDescriptorSet set_ = VK_NULL_HANDLE;  // freed with the pool
  vk::CommandPool command_pool_;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;  // freed with the pool
  vk::Fence fence_;
  vk::QueryPool timestamps_;
  vk::HostBuffer inputs_;
  vk::Buffer stats_;
  vk::Buffer partials_;
  vk::HostBuffer results_;
  vk::HostBuffer frames_;
  vk::PairKernel preferred_ = vk::PairKernel::tiled;
  uint32_t max_workgroup_size_ = 1;
  double pipeline_ms_ = 0.0;
  TransferBytes last_transfer_;
  bool descriptors_stale_ = true;
  bool lost_ = false;
  int allocations_ = 0;
  std::optional<double> last_time_ms_;
};

}  // namespace

Result<std::unique_ptr<VulkanScorer>> make_vulkan_scorer(const ScorerOptions& options,
                                                         const VulkanTuning& tuning) {
  auto scorer = std::make_unique<VulkanScorerImpl>();
  LIDARQ_TRY(scorer->init(options, tuning));
  return std::unique_ptr<VulkanScorer>(std::move(scorer));
}

Result<std::unique_ptr<Scorer>> make_vulkan_scorer(const ScorerOptions& options) {
  auto scorer = make_vulkan_scorer(options, VulkanTuning{});
  if (!scorer) return scorer.error();
  return std::unique_ptr<Scorer>(std::move(scorer).value());
}

}  // namespace lidarq
