#pragma once
// The compute kernels by name: SPIR-V embedded at build time (shaders/CMakeLists.txt), never
// loaded from a path.

#include <cstdint>
#include <span>

namespace lidarq::vk {

/// The passes of the Vulkan scorer, in the order they run (shaders/README.md).
/// cell_pairs and cell_pairs_tiled are alternatives for pass 2 (FramePlan::pair_kernel);
/// `empty` does nothing and measures the fixed cost of a dispatch (bench/).
/// cell_stats_lanes / cell_finish_lanes likewise for passes 1 and 3 (FramePlan::lanes).
enum class Kernel {
  cell_stats, cell_stats_lanes, cell_pairs, cell_pairs_tiled, cell_finish, cell_finish_lanes,
  frame_score, empty
};
inline constexpr int kKernelCount = 8;

/// How a kernel reduces across its workgroup.
enum class Reduction {
  subgroup,  // subgroupAdd/subgroupMax, then shared memory across subgroups
  shared,    // shared-memory tree only, for devices without subgroup arithmetic in compute
};

/// The passes of the device projection (vulkan/point_projection.hpp), in their order.
enum class ProjectionKernel { points, insert, winner, image };

const char* to_string(Kernel k);
const char* to_string(ProjectionKernel k);
/// The SPIR-V of a projection pass (it needs shaderFloat64).
std::span<const uint32_t> spirv(ProjectionKernel kernel);
const char* to_string(Reduction r);
/// The SPIR-V of one kernel variant (kernels that do not reduce have one, whatever `reduction`).
std::span<const uint32_t> spirv(Kernel kernel, Reduction reduction);

}  // namespace lidarq::vk
