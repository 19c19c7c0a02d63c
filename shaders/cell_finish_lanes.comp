#version 450
// Pass 3 with one invocation per cell: sums the cell's pair partials and applies the metric's
// per-cell rules, without cell_finish's workgroup and barriers per cell.
#extension GL_GOOGLE_include_directive : require
#define LIDARQ_SUBGROUP_REDUCE 0
#include "common.glsl"
#include "cell_rules.glsl"

void main() {
  const uint cell = group_index() * WG_SIZE + gl_LocalInvocationID.x;
  if (cell >= pc.cells) return;
  const uint per_cell = pc.pair_blocks * pc.pair_chunks;
  vec2 sums = vec2(0.0);
  for (uint p = 0u; p < per_cell; ++p) sums += partials[cell * per_cell + p];
  cells[cell] = finish_cell(stats[cell], sums);
}
