// Pass 3, one workgroup per cell: sums the cell's pair partials and applies the metric's
// per-cell rules (lidarq::moran_from_sums and intensity_multiplier, src/core/metric.cpp).
#include "common.glsl"

float moran_from_sums(uint n, float numerator, float weight_sum, float denominator,
                      bool all_equal) {
  if (n == 0u) return quiet_nan();
  if (n <= 2u) return -1.0;
  if (all_equal || !(denominator > 0.0)) return 1.0;
  return (float(n) / weight_sum) * (numerator / denominator);
}

float intensity_multiplier(float mean_intensity) {
  if (pc.use_gamma == 0u) return 1.0;
  // Clamped to [0, 1] like the host rule: a negative mean intensity counts as zero.
  float deficit = clamp((pc.gamma_ref - mean_intensity) / pc.gamma_ref, 0.0, 1.0);
  return exp(pc.k * deficit);
}

void main() {
  uint cell = group_index();
  if (cell >= pc.cells) return;  // the whole workgroup leaves together
  uint lid = gl_LocalInvocationID.x;

  uint per_cell = pc.pair_blocks * pc.pair_chunks;
  vec4 sums = vec4(0.0);
  for (uint p = lid; p < per_cell; p += WG_SIZE) sums.xy += partials[cell * per_cell + p];
  sums = wg_sum(sums);

  if (lid == 0u) {
    CellStats s = stats[cell];
    CellResult r;
    r.n = s.n;
    r.moran = moran_from_sums(s.n, sums.x, sums.y, s.sum_z2, s.all_equal != 0u);
    r.mean_intensity = s.n > 0u ? s.mean_intensity : quiet_nan();
    r.multiplier = s.n > 0u ? intensity_multiplier(s.mean_intensity) : 1.0;
    cells[cell] = r;
  }
}
