// The Vulkan scorer: four compute passes in one command buffer per submission of one frame or a
// batch of frames (shaders/README.md), buffers kept across submissions and grown only when a
// larger one arrives.

#include "vulkan/vulkan_scorer.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <deque>
#include <limits>
#include <map>
#include <tuple>

#include <fmt/format.h>

#include "core/image_checks.hpp"
#include "vulkan/frame_plan.hpp"
#include "vulkan/handles.hpp"
#include "vulkan/point_projection.hpp"
#include "vulkan/shader_registry.hpp"
#include "vulkan/submission_slot.hpp"

namespace lidarq {
namespace {

using vk::check;
using vk::memory_barrier;

// Submissions that can be in flight at once (Scorer::start): one computing, one uploading.
constexpr int kSlots = 2;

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

// The largest storage buffer a plan binds, in bytes: what the device's
// maxStorageBufferRange must hold.
uint64_t largest_buffer(const vk::FramePlan& plan) {
  return std::max<uint64_t>({plan.input_floats * sizeof(float), plan.stats_bytes,
                             plan.partials_bytes, plan.results_bytes, plan.frames_bytes});
}

void compute_to_compute(VkCommandBuffer cmd) {
  memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
          VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
          VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
}

class VulkanScorerImpl final : public VulkanScorer {
 public:
  ~VulkanScorerImpl() override {
    if (device_.get() != VK_NULL_HANDLE) vkDeviceWaitIdle(device_.get());
  }

  Status init(const ScorerOptions& options, const VulkanTuning& tuning) {
    preferred_ = tuning.force_workgroup_kernels ? vk::PairKernel::pixels : vk::PairKernel::tiled;
    force_staging_ = tuning.force_staging;
    force_storage_inputs_ = tuning.force_storage_inputs;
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
    auto device = vk::Device::create((*physical)[selection->index], infos[selection->index]);
    if (!device) return device.error();
    device_ = std::move(device).value();
    const VkDevice dev = device_.get();
    max_workgroup_size_ = vk::max_workgroup_size(device_.info());
    reduction_ = device_.info().subgroup_arithmetic() && !tuning.force_shared_reduction
                     ? vk::Reduction::subgroup
                     : vk::Reduction::shared;

    static_assert(shader::kBindingInputTexels == shader::kBindingCount &&
                  shader::kBindingInputQuads == shader::kBindingCount + 1);
    if (!device_.info().float_texel_buffers)
      return fail(Errc::unsupported, fmt::format("{} cannot read float texel buffers "
                                                 "(Vulkan makes them mandatory)",
                                                 device_.info().name));
    auto set_layout = vk::DescriptorSetLayout::create(dev, shader::kBindingCount, 2);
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

    auto pool = vk::DescriptorPool::create(dev, kSlots, kSlots * shader::kBindingCount, 2 * kSlots);
    if (!pool) return pool.error();
    descriptor_pool_ = std::move(pool).value();
    auto commands = vk::CommandPool::create(dev, device_.queue_family());
    if (!commands) return commands.error();
    command_pool_ = std::move(commands).value();
    if (device_.info().timestamps) {
      auto queries = vk::QueryPool::create_timestamps(dev, 2 * kSlots);
      if (!queries) return queries.error();
      timestamps_ = std::move(queries).value();
    }
    // Slots own no buffers until a frame needs them, so the second costs nothing to a caller
    // that never has two frames in flight.
    for (int i = 0; i < kSlots; ++i) {
      auto slot = vk::SubmissionSlot::create(device_, command_pool_, descriptor_pool_,
                                             set_layout_.get(), timestamps_.get(),
                                             static_cast<uint32_t>(2 * i), tuning.force_staging);
      if (!slot) return slot.error();
      slots_.push_back(std::move(slot).value());
    }
    return {};
  }

  Result<FrameScore> score(const RangeImage& image, const MetricConfig& config) override {
    auto one = score_batch(std::span<const RangeImage>(&image, 1), config);
    if (!one) return one.error();
    return std::move(one->front());
  }

  // One frame in one submission, read back into the caller's result: no vector of results
  // and no ticket queue, so a kept result is refilled without allocating.
  Status score_into(const RangeImage& image, const MetricConfig& config, FrameScore& out) override {
    auto slot = submit_one(image, config);
    if (!slot) return slot.error();
    LIDARQ_TRY(noting_loss(finish(**slot)));
    (*slot)->read_back(0, out);
    return {};
  }

  // Runs of stackable frames go out as one submission each (at most kMaxBatchFrames frames and
  // what the buffers allow), so a batch of one sensor's frames costs one submit and one wait.
  Result<std::vector<FrameScore>> score_batch(std::span<const RangeImage> images,
                                              const MetricConfig& config) override {
    if (lost_) return lost_error();
    for (const RangeImage& image : images) LIDARQ_TRY(check_image(image, config));
    vk::SubmissionSlot* slot = free_slot();
    if (!slot) return too_many_in_flight();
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
      LIDARQ_TRY(noting_loss(submit_frames(*slot, images.subspan(begin, end - begin), plan)));
      LIDARQ_TRY(noting_loss(finish(*slot)));
      for (uint32_t f = 0; f < plan.frames; ++f) out.push_back(slot->read_back(f));
      begin = end;
    }
    return out;
  }

  // Uploads and submits one frame in a free slot and returns without waiting: while the device
  // computes it, the caller can prepare, upload and submit the next frame in the other slot.
  Result<Ticket> start(const RangeImage& image, const MetricConfig& config) override {
    auto slot = submit_one(image, config);
    if (!slot) return slot.error();
    const Ticket ticket{next_ticket_++};
    in_flight_.push_back({*slot, ticket.id});
    return ticket;
  }

  Result<Ticket> start_points(const PointCloud& cloud, const ImageGeometry& geometry,
                              const MetricConfig& config, bool read_back_image) override {
    if (lost_) return lost_error();
    LIDARQ_TRY(validate(geometry));
    LIDARQ_TRY(validate(config, geometry));
    LIDARQ_TRY(vk::check_device_projection(cloud, geometry, device_.info()));
    vk::SubmissionSlot* slot = free_slot();
    if (!slot) return too_many_in_flight();
    const vk::FramePlan plan = vk::plan_frame(geometry, config, device_.info(), 1, preferred_);
    LIDARQ_TRY(check_limits(geometry, plan));
    LIDARQ_TRY(noting_loss(ensure_projection()));
    const int index = static_cast<int>(slot - slots_.data());
    LIDARQ_TRY(noting_loss(projection_->classify(index, cloud, geometry, allocations_)));
    if (read_back_image)
      LIDARQ_TRY(noting_loss(projection_->reserve_readback(
          index, static_cast<std::size_t>(geometry.pixels()), allocations_)));
    // The recorder captures one pointer, which std::function keeps without allocating (the
    // five references it captured each cost a frame an allocation).
    struct Recording {
      VulkanScorerImpl& self;
      vk::SubmissionSlot& slot;
      const vk::FramePlan& plan;
      int index;
      bool read_back_image;
    } const r{*this, *slot, plan, index, read_back_image};
    LIDARQ_TRY(noting_loss(slot->submit_projected(
        plan, geometry,
        [&r](VkCommandBuffer cmd, VkDescriptorSet set) {
          r.self.projection_->record_image(r.index, cmd);
          r.self.projection_->record_copy_image(r.index, cmd, r.slot.inputs_buffer());
          if (r.read_back_image) r.self.projection_->record_readback(r.index, cmd);
          return r.self.record_kernels(cmd, set, r.plan);
        },
        allocations_)));
    const Ticket ticket{next_ticket_++};
    in_flight_.push_back({slot, ticket.id, index, read_back_image});
    return ticket;
  }

  std::optional<ProjectionStats> last_projection_stats() const override {
    return last_projection_stats_;
  }

  Status last_projected_image(const ImageGeometry& geometry, RangeImage& out) const override {
    if (last_image_ < 0)
      return fail(Errc::invalid_argument,
                  "last_projected_image: the last frame collected was not started by "
                  "start_points with read_back_image");
    return projection_->read_image(last_image_, geometry, out);
  }

  Result<RangeImage> project_on_device(const PointCloud& cloud, const ImageGeometry& geometry,
                                       ProjectionStats* stats) override {
    if (lost_) return lost_error();
    LIDARQ_TRY(validate(geometry));
    LIDARQ_TRY(vk::check_device_projection(cloud, geometry, device_.info()));
    vk::SubmissionSlot* slot = free_slot();
    if (!slot) return too_many_in_flight();
    LIDARQ_TRY(noting_loss(ensure_projection()));
    const int index = static_cast<int>(slot - slots_.data());
    RangeImage image;
    LIDARQ_TRY(noting_loss(projection_->project(index, cloud, geometry, image, allocations_)));
    if (stats) *stats = projection_->stats(index);
    last_transfer_ = {projection_->upload_bytes(index),
                      static_cast<uint64_t>(geometry.pixels()) * 8};
    return image;
  }

  Result<FrameScore> collect(Ticket ticket) override {
    auto slot = finish_oldest(ticket);
    if (!slot) return slot.error();
    return (*slot)->read_back(0);
  }

  Status collect_into(Ticket ticket, FrameScore& out) override {
    auto slot = finish_oldest(ticket);
    if (!slot) return slot.error();
    (*slot)->read_back(0, out);
    return {};
  }

  int max_in_flight() const override { return kSlots; }

  Result<double> empty_submission_ms() override {
    if (lost_) return lost_error();
    vk::SubmissionSlot* slot = free_slot();
    if (!slot) return too_many_in_flight();
    const auto start = std::chrono::steady_clock::now();
    auto p = pipeline(vk::Kernel::empty, max_workgroup_size_);
    if (!p) return p.error();
    LIDARQ_TRY(noting_loss(slot->submit_probe([&](VkCommandBuffer cmd, VkDescriptorSet) {
      vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, *p);
      vkCmdDispatch(cmd, 1, 1, 1);
      memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                     VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
      return Status{};
    })));
    LIDARQ_TRY(noting_loss(slot->wait()));
    last_time_ms_ = slot->device_time_ms();
    return ms_since(start);
  }

  Backend backend() const override { return Backend::vulkan; }
  std::string device() const override { return device_.info().name; }
  const DeviceInfo& device_info() const override { return device_.info(); }
  std::optional<double> last_device_time_ms() const override { return last_time_ms_; }
  bool uses_subgroups() const override { return reduction_ == vk::Reduction::subgroup; }
  int buffer_allocations() const override { return allocations_; }
  TransferBytes last_transfer_bytes() const override { return last_transfer_; }
  double pipeline_creation_ms() const override { return pipeline_ms_; }

 private:
  // Checks, uploads and submits one frame in a free slot, without waiting: the slot.
  Result<vk::SubmissionSlot*> submit_one(const RangeImage& image, const MetricConfig& config) {
    if (lost_) return lost_error();
    LIDARQ_TRY(check_image(image, config));
    vk::SubmissionSlot* slot = free_slot();
    if (!slot) return too_many_in_flight();
    const vk::FramePlan plan = vk::plan_frame(image.geometry, config, device_.info(), 1,
                                              preferred_);
    LIDARQ_TRY(check_limits(image.geometry, plan));
    LIDARQ_TRY(noting_loss(submit_frames(*slot, std::span<const RangeImage>(&image, 1), plan)));
    return slot;
  }

  // Waits for the oldest frame in flight, which `ticket` must be: its slot, to read back.
  Result<vk::SubmissionSlot*> finish_oldest(Ticket ticket) {
    if (in_flight_.empty() || in_flight_.front().ticket != ticket.id)
      return fail(Errc::invalid_argument,
                  "collect: not the oldest frame in flight (frames are collected in start order)");
    vk::SubmissionSlot* slot = in_flight_.front().slot;
    const int projected = in_flight_.front().projection;
    const bool read_back = in_flight_.front().read_back_image;
    in_flight_.pop_front();
    last_image_ = -1;
    // Lost while this frame was in flight (collecting the other one, or a start): its results
    // are not to be trusted even if its fence signals, and a second bounded wait on a device
    // that may never signal would stall the caller again (the slot stays busy; nothing
    // reuses it).
    if (lost_) return lost_error();
    LIDARQ_TRY(noting_loss(finish(*slot)));
    last_projection_stats_.reset();
    if (projected >= 0) {
      // The image came from the points: what crossed to the device is them, the host's
      // decisions and the row angles.
      last_projection_stats_ = projection_->stats(projected);
      if (read_back) last_image_ = projected;
      const vk::FramePlan& plan = slot->plan();
      last_transfer_.upload = projection_->upload_bytes(projected) +
                              (plan.input_floats - plan.constants.angle_offset) * sizeof(float);
    }
    return slot;
  }

  static Error lost_error() {
    return fail(Errc::device_lost, "the Vulkan device was lost; create a new scorer");
  }

  static Error too_many_in_flight() {
    return fail(Errc::invalid_argument,
                fmt::format("{} frames started and not collected; collect one first", kSlots));
  }

  // Remembers a lost device, after which the scorer refuses every frame.
  Status noting_loss(Status status) {
    if (!status && status.error().code == Errc::device_lost) lost_ = true;
    return status;
  }

  vk::SubmissionSlot* free_slot() {
    for (vk::SubmissionSlot& slot : slots_)
      if (!slot.busy()) return &slot;
    return nullptr;
  }

  // The most frames of `g` one submission takes: kMaxBatchFrames, within the pixel count the
  // shaders count exactly and the device's largest storage buffer (at least one frame, whose
  // own limits check_limits reports).
  std::size_t frames_per_submission(const ImageGeometry& g, const MetricConfig& config) const {
    const vk::FramePlan one = vk::plan_frame(g, config, device_.info(), 1, preferred_);
    const uint64_t largest = std::max<uint64_t>(largest_buffer(one), 1);
    const uint64_t pixels = std::max<uint64_t>(static_cast<uint64_t>(g.pixels()), 1);
    const uint64_t room = std::min<uint64_t>({shader::kMaxBatchFrames, kMaxPixels / pixels,
                                              device_.info().max_storage_buffer_range / largest});
    return static_cast<std::size_t>(std::max<uint64_t>(room, 1));
  }

  Status check_limits(const ImageGeometry& g, const vk::FramePlan& plan) const {
    const DeviceInfo& d = device_.info();
    LIDARQ_TRY(vk::check_loop_budget(plan, d));
    if (static_cast<uint64_t>(g.pixels()) * plan.frames > kMaxPixels)
      return fail(Errc::unsupported, fmt::format("a {}x{} image is beyond the {} pixels the "
                                                 "Vulkan scorer counts exactly",
                                                 g.rows, g.cols, kMaxPixels));
    const uint64_t largest = largest_buffer(plan);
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

  // The kernel's pipeline for `workgroup` invocations, reading its inputs as `inputs` says
  // (shader::kInputs*), made on first use.
  Result<VkPipeline> pipeline(vk::Kernel kernel, uint32_t workgroup,
                              uint32_t inputs = shader::kInputsStorage) {
    const auto key = std::make_tuple(kernel, workgroup, inputs);
    auto it = pipelines_.find(key);
    if (it != pipelines_.end()) return it->second.get();
    const auto start = std::chrono::steady_clock::now();
    const std::array<std::pair<uint32_t, uint32_t>, 2> constants{
        {{shader::kSpecWorkgroupSize, workgroup}, {shader::kSpecTexelInputs, inputs}}};
    auto p = vk::Pipeline::create(device_.get(), pipeline_layout_.get(),
                                  modules_[static_cast<int>(kernel)].get(), constants);
    if (!p) return p.error().with_context(to_string(kernel));
    pipeline_ms_ += ms_since(start);
    const VkPipeline handle = p->get();
    pipelines_.emplace(key, std::move(p).value());
    return handle;
  }

  Status dispatch(VkCommandBuffer cmd, vk::Kernel kernel, uint32_t workgroup, uint64_t groups,
                  uint32_t inputs = shader::kInputsStorage) {
    auto p = pipeline(kernel, workgroup, inputs);
    if (!p) return p.error();
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, *p);
    const vk::GroupCount count = vk::fold_groups(groups, device_.info());
    vkCmdDispatch(cmd, count.x, count.y, 1);
    return {};
  }

  // The four passes of `plan` (between the slot's upload and read-back).
  Status record_kernels(VkCommandBuffer cmd, VkDescriptorSet set, const vk::FramePlan& plan) {
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_layout_.get(), 0, 1,
                            &set, 0, nullptr);
    vkCmdPushConstants(cmd, pipeline_layout_.get(), VK_SHADER_STAGE_COMPUTE_BIT, 0,
                       sizeof(plan.constants), &plan.constants);
    const uint32_t cells = plan.constants.cells;
    const bool texels = plan.texel_inputs && !force_storage_inputs_;
    const uint32_t inputs = !texels                ? shader::kInputsStorage
                            : plan.quad_segments ? shader::kInputsQuads
                                                 : shader::kInputsTexels;
    const uint64_t lane_groups = vk::ceil_div(cells, plan.lane_workgroup);
    if (plan.lanes)
      LIDARQ_TRY(dispatch(cmd, vk::Kernel::cell_stats_lanes, plan.lane_workgroup, lane_groups,
                          inputs));
    else
      LIDARQ_TRY(dispatch(cmd, vk::Kernel::cell_stats, plan.cell_workgroup, cells));
    compute_to_compute(cmd);
    if (plan.pair_kernel == vk::PairKernel::tiled)
      LIDARQ_TRY(dispatch(cmd, vk::Kernel::cell_pairs_tiled, plan.tiled_workgroup,
                          plan.pair_groups, inputs));
    else
      LIDARQ_TRY(dispatch(cmd, vk::Kernel::cell_pairs, plan.cell_workgroup, plan.pair_groups));
    compute_to_compute(cmd);
    if (plan.lanes)
      LIDARQ_TRY(dispatch(cmd, vk::Kernel::cell_finish_lanes, plan.lane_workgroup, lane_groups));
    else
      LIDARQ_TRY(dispatch(cmd, vk::Kernel::cell_finish, plan.cell_workgroup, cells));
    compute_to_compute(cmd);
    return dispatch(cmd, vk::Kernel::frame_score, plan.frame_workgroup, plan.frames);
  }

  // Fills the slot with `images` (plan.frames of them, stackable), records and submits.
  Status submit_frames(vk::SubmissionSlot& slot, std::span<const RangeImage> images,
                       const vk::FramePlan& plan) {
    return slot.submit(plan, images, [&](VkCommandBuffer cmd, VkDescriptorSet set) {
      return record_kernels(cmd, set, plan);
    }, allocations_);
  }

  // Waits for the slot's submission; what it moved and how long the device took become the
  // scorer's "last" figures.
  Status finish(vk::SubmissionSlot& slot) {
    LIDARQ_TRY(slot.wait());
    const vk::FramePlan& plan = slot.plan();
    last_transfer_ = {plan.input_floats * sizeof(float), plan.results_bytes + plan.frames_bytes};
    last_time_ms_ = slot.device_time_ms();
    return {};
  }

  // The device projection, made on first use (its kernels need shaderFloat64: callers check
  // check_device_projection first).
  Status ensure_projection() {
    if (projection_) return {};
    auto p = vk::DeviceProjection::create(device_, kSlots, force_staging_);
    if (!p) return p.error();
    projection_ = std::move(p).value();
    return {};
  }

  // Declaration order is teardown order reversed: everything below the device dies first,
  // the instance (and the validation log it keeps alive) last.
  vk::Instance instance_;
  vk::Device device_;
  vk::Reduction reduction_ = vk::Reduction::shared;
  vk::DescriptorSetLayout set_layout_;
  vk::PipelineLayout pipeline_layout_;
  std::array<vk::ShaderModule, vk::kKernelCount> modules_;
  std::map<std::tuple<vk::Kernel, uint32_t, uint32_t>, vk::Pipeline> pipelines_;
  vk::DescriptorPool descriptor_pool_;
  vk::CommandPool command_pool_;
  vk::QueryPool timestamps_;
  std::vector<vk::SubmissionSlot> slots_;        // kSlots, made in init; never reallocated
  std::optional<vk::DeviceProjection> projection_;  // one set of buffers per slot
  bool force_staging_ = false;
  bool force_storage_inputs_ = false;
  std::optional<ProjectionStats> last_projection_stats_;
  struct InFlight {
    vk::SubmissionSlot* slot;
    uint64_t ticket;
    int projection = -1;  // the device projection's slot, for a start_points frame
    bool read_back_image = false;
  };
  int last_image_ = -1;  // the projection slot holding the last collected frame's image
  std::deque<InFlight> in_flight_;  // started with start(), in start order
  uint64_t next_ticket_ = 1;
  vk::PairKernel preferred_ = vk::PairKernel::tiled;
  uint32_t max_workgroup_size_ = 1;
  double pipeline_ms_ = 0.0;
  TransferBytes last_transfer_;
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
