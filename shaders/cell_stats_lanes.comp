#version 450
// Pass 1 with one invocation per cell (cells of at most kLaneMaxPixels pixels): cell_stats'
// sums without its workgroup of invocations and barriers per cell, which lavapipe pays for
// dearly when cells are many and small. Compensated (Kahan) sums keep the digits the
// workgroup tree kept.
#extension GL_GOOGLE_include_directive : require
#define LIDARQ_SUBGROUP_REDUCE 0
#include "common.glsl"
#include "cell_rules.glsl"

// s += x with the lost low-order part carried in c.
void kahan_add(inout float s, inout float c, float x) {
  const float y = x - c;
  const float t = s + y;
  c = (t - s) - y;
  s = t;
}

void main() {
  const uint cell = group_index() * WG_SIZE + gl_LocalInvocationID.x;
  if (cell >= pc.cells) return;
  const uint u0 = (cell / pc.grid_cols) * pc.cell_rows;
  const uint first = u0 * pc.image_cols + (cell % pc.grid_cols) * pc.cell_cols;

  float n = 0.0, lo = kFloatMax, hi = -kFloatMax;
  vec2 sum = vec2(0.0), carry = vec2(0.0);  // r, intensity
  for (uint du = 0u; du < pc.cell_rows; ++du)
    for (uint dv = 0u; dv < pc.cell_cols; ++dv) {
      const uint idx = first + du * pc.image_cols + dv;
      const float r = inputs[idx];
      const bool valid = r > 0.0;
      n += valid ? 1.0 : 0.0;
      kahan_add(sum.x, carry.x, valid ? r : 0.0);
      kahan_add(sum.y, carry.y, valid ? inputs[pc.intensity_offset + idx] : 0.0);
      lo = valid ? min(lo, r) : lo;
      hi = valid ? max(hi, r) : hi;
    }
  const float mean0 = n > 0.0 ? sum.x / n : 0.0;
  vec2 centred = vec2(0.0), carry2 = vec2(0.0);  // sum z, sum z^2
  for (uint du = 0u; du < pc.cell_rows; ++du)
    for (uint dv = 0u; dv < pc.cell_cols; ++dv) {
      const float r = inputs[first + du * pc.image_cols + dv];
      const float z = r > 0.0 ? r - mean0 : 0.0;
      kahan_add(centred.x, carry2.x, z);
      kahan_add(centred.y, carry2.y, z * z);
    }
  stats[cell] = make_stats(n, sum.x, sum.y, lo, hi, centred);
}
