#pragma once
// The compute kernels by name: SPIR-V embedded at build time (shaders/CMakeLists.txt), never
// loaded from a path.

#include <cstdint>
#include <span>

namespace lidarq::vk {

/// The passes of the Vulkan scorer, in the order they run (shaders/README.md).
enum class Kernel { cell_stats, cell_pairs, cell_finish, frame_score };
inline constexpr int kKernelCount = 4;

/// How a kernel reduces across its workgroup.
enum class Reduction {
  subgroup,  // subgroupAdd/subgroupMax, then shared memory across subgroups
  shared,    // shared-memory tree only, for devices without subgroup arithmetic in compute
};

const char* to_string(Kernel k);
const char* to_string(Reduction r);
/// The SPIR-V of one kernel variant.
std::span<const uint32_t> spirv(Kernel kernel, Reduction reduction);

}  // namespace lidarq::vk
