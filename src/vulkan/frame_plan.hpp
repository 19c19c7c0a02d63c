#pragma once
// How a frame's metric maps onto dispatches: workgroup sizes within the device's limits, the
// pair-pass decomposition, and buffer sizes. Pure, computed per frame on the host.

#include <cstdint>

#include "lidarq/devices.hpp"
#include "lidarq/metric.hpp"
#include "shader_config.h"

namespace lidarq::vk {

/// Integer division rounding up: every group count comes from here.
constexpr uint32_t ceil_div(uint64_t a, uint64_t b) { return static_cast<uint32_t>((a + b - 1) / b); }

/// Group counts beyond maxComputeWorkGroupCount[0] folded into y (shaders unfold them).
struct GroupCount {
  uint32_t x = 1, y = 1;
};
GroupCount fold_groups(uint64_t groups, const DeviceInfo& device);

/// The largest workgroup every kernel may use on `device`: a power of two within
/// kMaxWorkgroupSize, the invocation and size limits and the shared memory.
uint32_t max_workgroup_size(const DeviceInfo& device);

struct FramePlan {
  uint32_t cell_workgroup = 0;   // cell_stats, cell_pairs, cell_finish
  uint32_t frame_workgroup = 0;  // frame_score
  uint64_t pair_groups = 0;      // cells * pair_blocks * pair_chunks
  uint64_t input_floats = 0;     // ranges, intensities, row angles
  uint64_t stats_bytes = 0, partials_bytes = 0, results_bytes = 0;
  shader::FrameConstants constants{};
};

/// The plan for one frame of `geometry` scored with `config` (already validated).
FramePlan plan_frame(const ImageGeometry& geometry, const MetricConfig& config,
                     const DeviceInfo& device);

}  // namespace lidarq::vk
