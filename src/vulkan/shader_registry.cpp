#include "vulkan/shader_registry.hpp"

#include <cstdint>

#include "lidarq_shaders/cell_finish_lanes_spv.h"
#include "lidarq_shaders/cell_finish_shared_spv.h"
#include "lidarq_shaders/cell_finish_subgroup_spv.h"
#include "lidarq_shaders/cell_pairs_shared_spv.h"
#include "lidarq_shaders/cell_pairs_subgroup_spv.h"
#include "lidarq_shaders/cell_pairs_tiled_spv.h"
#include "lidarq_shaders/cell_stats_lanes_spv.h"
#include "lidarq_shaders/cell_stats_shared_spv.h"
#include "lidarq_shaders/cell_stats_subgroup_spv.h"
#include "lidarq_shaders/empty_spv.h"
#include "lidarq_shaders/frame_score_shared_spv.h"
#include "lidarq_shaders/frame_score_subgroup_spv.h"
#include "lidarq_shaders/project_image_spv.h"
#include "lidarq_shaders/project_insert_spv.h"
#include "lidarq_shaders/project_points_spv.h"
#include "lidarq_shaders/project_winner_spv.h"

namespace lidarq::vk {

const char* to_string(Kernel k) {
  switch (k) {
    case Kernel::cell_stats: return "cell_stats";
    case Kernel::cell_pairs: return "cell_pairs";
    case Kernel::cell_pairs_tiled: return "cell_pairs_tiled";
    case Kernel::cell_stats_lanes: return "cell_stats_lanes";
    case Kernel::cell_finish_lanes: return "cell_finish_lanes";
    case Kernel::empty: return "empty";
    case Kernel::cell_finish: return "cell_finish";
    case Kernel::frame_score: return "frame_score";
  }
  return "?";
}

namespace {
template <std::size_t N>
std::span<const uint32_t> words(const uint32_t (&spv)[N]) {
  return spv;
}
}  // namespace

const char* to_string(Reduction r) { return r == Reduction::subgroup ? "subgroup" : "shared"; }

std::span<const uint32_t> spirv(Kernel kernel, Reduction reduction) {
  const bool sg = reduction == Reduction::subgroup;
  switch (kernel) {
    case Kernel::cell_stats: return sg ? words(cell_stats_subgroup_spv) : words(cell_stats_shared_spv);
    case Kernel::cell_pairs: return sg ? words(cell_pairs_subgroup_spv) : words(cell_pairs_shared_spv);
    case Kernel::cell_pairs_tiled: return words(cell_pairs_tiled_spv);
    case Kernel::cell_stats_lanes: return words(cell_stats_lanes_spv);
    case Kernel::cell_finish_lanes: return words(cell_finish_lanes_spv);
    case Kernel::empty: return words(empty_spv);
    case Kernel::cell_finish: return sg ? words(cell_finish_subgroup_spv) : words(cell_finish_shared_spv);
    case Kernel::frame_score: return sg ? words(frame_score_subgroup_spv) : words(frame_score_shared_spv);
  }
  return {};
}

const char* to_string(ProjectionKernel k) {
  switch (k) {
    case ProjectionKernel::points: return "project_points";
    case ProjectionKernel::insert: return "project_insert";
    case ProjectionKernel::winner: return "project_winner";
    case ProjectionKernel::image: return "project_image";
  }
  return "?";
}

std::span<const uint32_t> spirv(ProjectionKernel kernel) {
  switch (kernel) {
    case ProjectionKernel::points: return words(project_points_spv);
    case ProjectionKernel::insert: return words(project_insert_spv);
    case ProjectionKernel::winner: return words(project_winner_spv);
    case ProjectionKernel::image: return words(project_image_spv);
  }
  return {};
}

}  // namespace lidarq::vk
