// Pass 2, the O(n^2) part: one workgroup per (cell, block of WG_SIZE pixels i, chunk of
// kPairChunk pixels j). Each invocation owns one pixel i and accumulates sum_j w_ij z_j and
// sum_j w_ij over the chunk, j staged tile by tile in shared memory; the workgroup then sums
// z_i * that and the weights into one partial. No invocation loops more than kPairChunk
// times in all, whatever the cell size (lavapipe ends loops after 65,535 iterations).
#include "common.glsl"

// Pixel j as the tile holds it: centred range, row elevation, column in the cell, valid.
shared vec4 tile[WG_SIZE];

vec4 load_pixel(uint cell, uint p, CellStats s) {
  uint idx = pixel_index(cell, p);
  float r = inputs[idx];
  if (!valid_range(r)) return vec4(0.0);
  float el = inputs[pc.angle_offset + idx / pc.image_cols];
  return vec4((r - s.mean_range) - s.mean_correction, el, float(p % pc.cell_cols), 1.0);
}

void main() {
  uint group = group_index();
  uint per_cell = pc.pair_blocks * pc.pair_chunks;
  if (group >= pc.cells * per_cell) return;  // the whole workgroup leaves together
  uint cell = group / per_cell;
  uint block = (group % per_cell) / pc.pair_chunks;
  uint chunk = group % pc.pair_chunks;
  uint lid = gl_LocalInvocationID.x;

  CellStats s = stats[cell];
  // Such cells' I does not depend on the pair sums (moran_from_sums' special cases).
  if (s.n <= 2u || s.all_equal != 0u) {
    if (lid == 0u) partials[group] = vec2(0.0);
    return;
  }

  uint i = block * WG_SIZE + lid;
  vec4 pi = i < pc.cell_pixels ? load_pixel(cell, i, s) : vec4(0.0);
  bool inverse_square = pc.weights == kWeightsInverseSquare;
  float numerator = 0.0, weight_sum = 0.0;

  uint j_begin = chunk * kPairChunk;
  uint j_end = min(j_begin + kPairChunk, pc.cell_pixels);
  for (uint t = j_begin; t < j_end; t += WG_SIZE) {
    uint j = t + lid;
    tile[lid] = j < j_end ? load_pixel(cell, j, s) : vec4(0.0);
    barrier();
    if (pi.w != 0.0) {
      uint count = min(WG_SIZE, j_end - t);
      for (uint k = 0u; k < count; ++k) {
        vec4 pj = tile[k];
        if (pj.w == 0.0 || t + k == i) continue;
        float w = 1.0;
        if (inverse_square) {
          float daz = (pi.z - pj.z) * pc.delta_az;
          float del = pi.y - pj.y;
          w = 1.0 / (daz * daz + del * del);
        }
        numerator += w * pj.x;
        weight_sum += w;
      }
    }
    barrier();
  }

  vec4 total = wg_sum(vec4(pi.x * numerator, weight_sum, 0.0, 0.0));
  if (lid == 0u) partials[group] = total.xy;
}
