// Pass 1, one workgroup per cell: the count of valid pixels, the mean range and intensity,
// the sum of squared centred ranges and whether every range is equal. A second, centred pass
// finds the mean's rounding error (sum(r - mean) / n), kept beside it so float32 keeps the
// digits the pair sums need. Each invocation visits cell_pixels / WG_SIZE pixels per loop.
#include "common.glsl"
#include "cell_rules.glsl"

void main() {
  uint cell = group_index();
  if (cell >= pc.cells) return;  // the whole workgroup leaves together
  uint lid = gl_LocalInvocationID.x;

  vec4 sums = vec4(0.0);  // n, sum r, sum intensity, corrupt intensities
  vec4 extremes = vec4(-kFloatMax);       // -min r, max r
  for (uint p = lid; p < pc.cell_pixels; p += WG_SIZE) {
    uint idx = pixel_index(cell, p);
    float r = inputs[idx];
    if (valid_range(r)) {
      float g = inputs[pc.intensity_offset + idx];
      bool good = valid_intensity(g);
      sums += vec4(1.0, r, good ? g : 0.0, good ? 0.0 : 1.0);
      extremes = max(extremes, vec4(-r, r, 0.0, 0.0));
    }
  }
  sums = wg_sum(sums);
  extremes = wg_max(extremes);
  float n = sums.x;
  float mean0 = n > 0.0 ? sums.y / n : 0.0;

  vec4 centred = vec4(0.0);  // sum z, sum z^2
  for (uint p = lid; p < pc.cell_pixels; p += WG_SIZE) {
    float r = inputs[pixel_index(cell, p)];
    if (valid_range(r)) {
      float z = r - mean0;
      centred += vec4(z, z * z, 0.0, 0.0);
    }
  }
  centred = wg_sum(centred);

  if (lid == 0u) stats[cell] = make_stats(n, sums.y, sums.w > 0.0 ? quiet_nan() : sums.z, -extremes.x, extremes.y, centred.xy);
}
