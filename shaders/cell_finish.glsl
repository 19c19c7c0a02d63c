// Pass 3, one workgroup per cell: sums the cell's pair partials and applies the metric's
// per-cell rules (lidarq::moran_from_sums and intensity_multiplier, src/core/metric.cpp).
#include "common.glsl"

#include "cell_rules.glsl"

void main() {
  uint cell = group_index();
  if (cell >= pc.cells) return;  // the whole workgroup leaves together
  uint lid = gl_LocalInvocationID.x;

  uint per_cell = pc.pair_blocks * pc.pair_chunks;
  vec4 sums = vec4(0.0);
  for (uint p = lid; p < per_cell; p += WG_SIZE) sums.xy += partials[cell * per_cell + p];
  sums = wg_sum(sums);

  if (lid == 0u) cells[cell] = finish_cell(stats[cell], sums.xy);
}
