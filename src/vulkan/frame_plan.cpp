#include "vulkan/frame_plan.hpp"

#include <algorithm>
#include <bit>

namespace lidarq::vk {

GroupCount fold_groups(uint64_t groups, const DeviceInfo& device) {
  const uint64_t max_x = std::max<uint32_t>(device.max_workgroup_count[0], 1);
  if (groups <= max_x) return {static_cast<uint32_t>(std::max<uint64_t>(groups, 1)), 1};
  return {static_cast<uint32_t>(max_x), ceil_div(groups, max_x)};
}

uint32_t max_workgroup_size(const DeviceInfo& d) {
  // cell_pairs holds two vec4 per invocation in shared memory.
  const uint32_t by_shared = d.max_shared_memory / (2 * 16);
  const uint32_t limit = std::min({shader::kMaxWorkgroupSize, d.max_workgroup_invocations,
                                   d.max_workgroup_size[0], by_shared});
  return std::bit_floor(std::max<uint32_t>(limit, 1));
}

FramePlan plan_frame(const ImageGeometry& g, const MetricConfig& config, const DeviceInfo& d,
                     uint32_t frames, PairKernel preferred) {
  const GridShape grid = grid_shape(config, g);
  const uint32_t cell_pixels = static_cast<uint32_t>(grid.cell_pixels());
  const uint32_t cap = max_workgroup_size(d);
  // At least a subgroup, so subgroups are whole; at most what a cell fills.
  const uint32_t floor = std::min(cap, std::bit_ceil(std::max<uint32_t>(d.subgroup_size, 1)));
  FramePlan p;
  p.frames = frames;
  p.cell_workgroup = std::clamp(std::bit_ceil(cell_pixels), floor, cap);
  p.frame_workgroup = cap;

  shader::FrameConstants& c = p.constants;
  c.image_cols = static_cast<uint32_t>(g.cols);
  c.grid_cols = static_cast<uint32_t>(grid.cols);
  c.frame_cells = static_cast<uint32_t>(grid.cells());
  c.cells = c.frame_cells * frames;
  c.cell_rows = static_cast<uint32_t>(config.cell_rows);
  c.cell_cols = static_cast<uint32_t>(config.cell_cols);
  c.cell_pixels = cell_pixels;
  c.segments_per_row = ceil_div(static_cast<uint64_t>(config.cell_cols), shader::kPairTile);
  c.segments = c.segments_per_row * static_cast<uint32_t>(config.cell_rows);
  p.pair_kernel = preferred == PairKernel::tiled && c.segments <= shader::kTiledMaxSegments
                      ? PairKernel::tiled
                      : PairKernel::pixels;
  const uint32_t bands = c.cells / c.grid_cols;
  p.lanes = preferred == PairKernel::tiled && cell_pixels <= shader::kLaneMaxPixels;
  p.lane_workgroup = std::max(floor, std::min(cap, 64u));
  if (p.pair_kernel == PairKernel::tiled) {
    // Lanes are cells of one band: as many as the band has, in whole subgroups.
    p.tiled_workgroup = std::max(floor, std::min({std::bit_ceil(c.grid_cols), cap, 64u}));
    c.band_groups = ceil_div(c.grid_cols, p.tiled_workgroup);
    c.pair_blocks = ceil_div(c.segments, 2);  // segment s paired with S - 1 - s
    c.pair_chunks = 1;
    p.pair_groups = uint64_t{bands} * c.band_groups * c.pair_blocks;
  } else {
    c.pair_blocks = ceil_div(cell_pixels, p.cell_workgroup);
    c.pair_chunks = ceil_div(cell_pixels, shader::kPairChunk);
    p.pair_groups = uint64_t{c.cells} * c.pair_blocks * c.pair_chunks;
  }
  const uint64_t pixels = static_cast<uint64_t>(g.pixels()) * frames;
  c.intensity_offset = static_cast<uint32_t>(pixels);
  c.angle_offset = static_cast<uint32_t>(2 * pixels);
  c.weights = config.weights == Weights::uniform ? shader::kWeightsUniform
                                                 : shader::kWeightsInverseSquare;
  c.empty_cells = config.empty_cells == EmptyCells::zero ? shader::kEmptyZero : shader::kEmptySkip;
  c.intensity_mode = config.intensity == IntensityMode::directional ? shader::kIntensityDirectional
                                                                    : shader::kIntensityPaper;
  c.use_gamma = config.gamma_ref ? 1u : 0u;
  c.gamma_ref = config.gamma_ref ? static_cast<float>(*config.gamma_ref) : 1.0f;
  c.k = static_cast<float>(config.k);
  c.delta_az = static_cast<float>(g.delta_az());

  p.input_floats = 2 * pixels + static_cast<uint64_t>(g.rows) * frames;
  p.stats_bytes = uint64_t{c.cells} * sizeof(shader::CellStats);
  p.partials_bytes = uint64_t{c.cells} * c.pair_blocks * c.pair_chunks * 2 * sizeof(float);
  p.results_bytes = uint64_t{c.cells} * sizeof(shader::CellResult);
  p.frames_bytes = uint64_t{frames} * sizeof(shader::FrameResult);
  return p;
}

}  // namespace lidarq::vk
