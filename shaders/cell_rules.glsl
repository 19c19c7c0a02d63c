// The metric's per-cell rules (lidarq::moran_from_sums and intensity_multiplier,
// src/core/metric.cpp) and the CellStats record from a cell's sums, shared by the workgroup
// kernels (cell_stats, cell_finish) and their one-lane-per-cell twins (cell_lanes.comp).

float moran_from_sums(uint n, float numerator, float weight_sum, float denominator,
                      bool all_equal) {
  if (n == 0u) return quiet_nan();
  if (n <= 2u) return -1.0;
  if (all_equal || !(denominator > 0.0)) return 1.0;
  return (float(n) / weight_sum) * (numerator / denominator);
}

float intensity_multiplier(float mean_intensity) {
  if (pc.use_gamma == 0u) return 1.0;
  // A corrupt intensity (NaN mean) makes K NaN as on the host; clamp would drop the NaN.
  if (is_nan(mean_intensity)) return quiet_nan();
  // Clamped to [0, 1] like the host rule: a negative mean intensity counts as zero.
  float deficit = clamp((pc.gamma_ref - mean_intensity) / pc.gamma_ref, 0.0, 1.0);
  return exp(pc.k * deficit);
}

// From n, sum r, sum intensity (NaN when a valid pixel's intensity is corrupt), min and max r,
// and the centred sums (sum z, sum z^2) around mean0 = sum r / n.
CellStats make_stats(float n, float sum_r, float sum_intensity, float lo, float hi,
                     vec2 centred) {
  CellStats s;
  s.n = uint(n);
  s.mean_range = n > 0.0 ? sum_r / n : 0.0;
  s.mean_correction = n > 0.0 ? centred.x / n : 0.0;
  s.sum_z2 = n > 0.0 ? max(centred.y - centred.x * centred.x / n, 0.0) : 0.0;
  s.mean_intensity = n > 0.0 ? sum_intensity / n : 0.0;
  s.all_equal = (n > 0.0 && lo == hi) ? 1u : 0u;
  return s;
}

// The cell's result from its stats and its pair sums.
CellResult finish_cell(CellStats s, vec2 sums) {
  CellResult r;
  r.n = s.n;
  r.moran = moran_from_sums(s.n, sums.x, sums.y, s.sum_z2, s.all_equal != 0u);
  r.mean_intensity = s.n > 0u ? s.mean_intensity : quiet_nan();
  r.multiplier = s.n > 0u ? intensity_multiplier(s.mean_intensity) : 1.0;
  return r;
}
