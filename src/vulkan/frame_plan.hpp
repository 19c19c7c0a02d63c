#pragma once
// How a frame's metric maps onto dispatches: workgroup sizes within the device's limits, the
// pair-pass decomposition, and buffer sizes. Pure, computed per frame on the host.

#include <cstdint>

#include "lidarq/devices.hpp"
#include "lidarq/metric.hpp"
#include "lidarq/result.hpp"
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

/// Which kernel computes the pair sums.
enum class PairKernel {
  tiled,   // cell_pairs_tiled: lanes are a band's cells, weights once per tile (the default)
  pixels,  // cell_pairs: one pixel i per invocation, j staged in shared memory (any cell size)
};

struct FramePlan {
  uint32_t frames = 1;           // frames of one geometry in the submission
  PairKernel pair_kernel = PairKernel::tiled;
  bool lanes = true;             // passes 1 and 3 one invocation per cell (else per workgroup)
  uint32_t lane_workgroup = 0;   // cell_stats_lanes, cell_finish_lanes
  uint32_t cell_workgroup = 0;   // cell_stats, cell_finish and cell_pairs
  uint32_t tiled_workgroup = 0;  // cell_pairs_tiled: cells of a band per workgroup
  uint32_t frame_workgroup = 0;  // frame_score
  uint64_t pair_groups = 0;      // workgroups of the pair pass
  uint64_t loop_iterations = 0;  // the most loop trips one invocation of any kernel makes
  const char* loop_kernel = "";  // the kernel that makes them
  uint64_t input_floats = 0;     // ranges, intensities, row angles of every frame
  bool texel_inputs = false;     // the lane and tiled kernels read them through the texel view
  bool quad_segments = false;    // ... and the tiled kernel's segments four floats a fetch
  uint64_t stats_bytes = 0, partials_bytes = 0, results_bytes = 0, frames_bytes = 0;
  shader::FrameConstants constants{};
};

/// The plan for `frames` frames of `geometry` scored with `config` (already validated), stacked
/// as one image of frames x rows rows. `preferred` is taken where the cell allows it (the tiled
/// kernel needs at most kTiledMaxSegments segments a cell, the lane kernels at most
/// kLaneMaxPixels pixels); PairKernel::pixels also takes the workgroup kernels of passes 1, 3.
FramePlan plan_frame(const ImageGeometry& geometry, const MetricConfig& config,
                     const DeviceInfo& device, uint32_t frames = 1,
                     PairKernel preferred = PairKernel::tiled);

/// Loop trips one shader invocation may make on `device` in all (every loop counted together)
/// before the driver silently ends its loops: shader::kLavapipeLoopBudget on lavapipe, no limit
/// (UINT64_MAX) elsewhere.
uint64_t loop_budget(const DeviceInfo& device);

/// An error naming the cell when `plan` needs more loop trips in one invocation than `device`
/// allows (its sums would come back truncated, with no error from the driver).
Status check_loop_budget(const FramePlan& plan, const DeviceInfo& device);

}  // namespace lidarq::vk
