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
  uint64_t input_floats = 0;     // ranges, intensities, row angles of every frame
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

}  // namespace lidarq::vk
