#include "vulkan/frame_plan.hpp"

#include <algorithm>
#include <bit>
#include <limits>
#include <string_view>

#include <fmt/format.h>

#include "lidarq/range_image.hpp"

namespace lidarq::vk {

// The shaders' band of valid ranges and intensities is the host's (shader_config.h).
static_assert(shader::kMinValidRange == kMinRange && shader::kMaxValidRange == kMaxRange &&
              shader::kMaxValidIntensity == kMaxIntensity);
// cell_stats_lanes: two flat loops over the cell's pixels, each trip and the exit counted.
static_assert(2 * (uint64_t{shader::kLaneMaxPixels} + 1) <= shader::kLavapipeLoopBudget);

namespace {

// Segments past which a narrow cell (b < kPairTile / 2) takes the pixel kernel (plan_frame).
constexpr uint32_t kNarrowTiledMaxSegments = 256;

// Loop trips of one invocation of each kernel (shaders/README.md, "Loop bounds"): a loop of k
// trips counts k + 1 (its exit test), a nested loop's trips count for every outer trip.
uint64_t loop_trips(uint64_t k) { return k + 1; }

struct LoopCount {
  uint64_t trips = 0;
  const char* kernel = "";
};
void keep_max(LoopCount& m, uint64_t trips, const char* kernel) {
  if (trips > m.trips) m = {trips, kernel};
}

}  // namespace

uint64_t loop_budget(const DeviceInfo& d) {
  const bool lavapipe = d.driver_name == "llvmpipe" ||
                        std::string_view(d.name).find("llvmpipe") != std::string_view::npos;
  return lavapipe ? shader::kLavapipeLoopBudget : std::numeric_limits<uint64_t>::max();
}

Status check_loop_budget(const FramePlan& p, const DeviceInfo& d) {
  const uint64_t budget = loop_budget(d);
  if (p.loop_iterations <= budget) return {};
  const shader::FrameConstants& c = p.constants;
  const std::string what =
      std::string_view(p.loop_kernel) == "frame_score"
          ? fmt::format("frame of {} cells", c.frame_cells)
          : fmt::format("cell of {} rows ({}x{} pixels)", c.cell_rows, c.cell_rows, c.cell_cols);
  return fail(Errc::unsupported,
              fmt::format("{} exceeds this device's per-invocation loop budget: {} needs {} loop "
                          "iterations, {} ends loops after {}; use --backend cpu or {}",
                          what, p.loop_kernel, p.loop_iterations, d.name, budget,
                          std::string_view(p.loop_kernel) == "frame_score" ? "larger cells"
                                                                           : "a smaller cell"));
}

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
  // Tall narrow cells (b < kPairTile / 2 and many rows) leave the tiled kernel's tiles mostly
  // masked ((b / kPairTile)^2 of each is real pairs) and its lanes few (a band's cells); the
  // pixel kernel's lanes are the cell's own pixels. 8192 x 2 cells on a sparse 8192 x 4 image:
  // 44 s tiled, see the commit for the pixel kernel's time.
  const bool narrow = c.cell_cols < shader::kPairTile / 2 && c.segments > kNarrowTiledMaxSegments;
  p.pair_kernel = preferred == PairKernel::tiled && c.segments <= shader::kTiledMaxSegments && !narrow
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
  p.texel_inputs = d.float_texel_buffers && p.input_floats <= d.max_texel_buffer_elements;
  // Every segment starts on a multiple of four floats and none reaches past its cell.
  p.quad_segments = p.texel_inputs && p.pair_kernel == PairKernel::tiled && g.cols % 4 == 0 &&
                    config.cell_cols % shader::kPairTile == 0;
  p.stats_bytes = uint64_t{c.cells} * sizeof(shader::CellStats);
  p.partials_bytes = uint64_t{c.cells} * c.pair_blocks * c.pair_chunks * 2 * sizeof(float);

  // What each kernel of the plan loops, per invocation (the shaders' loops, kernel by kernel).
  LoopCount most;
  const uint64_t per_cell = uint64_t{c.pair_blocks} * c.pair_chunks;
  if (p.lanes) {
    keep_max(most, 2 * loop_trips(cell_pixels), "cell_stats_lanes");
    keep_max(most, loop_trips(per_cell), "cell_finish_lanes");
  } else {
    keep_max(most, 2 * loop_trips(ceil_div(cell_pixels, p.cell_workgroup)), "cell_stats");
    keep_max(most, loop_trips(ceil_div(per_cell, p.cell_workgroup)), "cell_finish");
  }
  if (p.pair_kernel == PairKernel::tiled) {
    // Segments s and S - 1 - s against every t below them: two loops of at most S + 1 trips
    // in all (counted with room to spare).
    keep_max(most, loop_trips(c.segments) + loop_trips(2), "cell_pairs_tiled");
  } else {
    const uint64_t tiles = ceil_div(shader::kPairChunk, p.cell_workgroup);
    keep_max(most, tiles * loop_trips(p.cell_workgroup) + loop_trips(tiles), "cell_pairs");
  }
  keep_max(most, loop_trips(ceil_div(c.frame_cells, p.frame_workgroup)), "frame_score");
  p.loop_iterations = most.trips;
  p.loop_kernel = most.kernel;
  p.results_bytes = uint64_t{c.cells} * sizeof(shader::CellResult);
  p.frames_bytes = uint64_t{frames} * sizeof(shader::FrameResult);
  return p;
}

}  // namespace lidarq::vk
