#version 450
// Pass 1 with one invocation per cell (cells of at most kLaneMaxPixels pixels): cell_stats'
// sums without its workgroup of invocations and barriers per cell, which lavapipe pays for
// dearly when cells are many and small. Compensated (Kahan) sums keep the digits the
// workgroup tree kept.
#extension GL_GOOGLE_include_directive : require
#define LIDARQ_SUBGROUP_REDUCE 0
#include "common.glsl"
#include "cell_rules.glsl"

// s += x with the lost low-order part carried in c. `precise`: without it the compiler may
// reassociate (t - s) - y to 0 and drop the compensation (a cell of one 2^24 intensity and
// 0.9 elsewhere would average 1024.0, not 1024.89994).
void kahan_add(inout float s, inout float c, float x) {
  precise float y = x - c;
  precise float t = s + y;
  precise float lost = (t - s) - y;
  c = lost;
  s = t;
}

// The image index of the pixel after `idx` in the cell's row-major order; `dv` is its column.
// One flat loop over the cell's pixels, not rows x columns: lavapipe counts every loop trip of
// an invocation against one budget (shader_config.h), the outer loop's too.
void next_pixel(inout uint idx, inout uint dv) {
  ++dv;
  ++idx;
  const bool wrap = dv == pc.cell_cols;
  dv = wrap ? 0u : dv;
  idx = wrap ? idx + (pc.image_cols - pc.cell_cols) : idx;
}

void main() {
  const uint cell = group_index() * WG_SIZE + gl_LocalInvocationID.x;
  if (cell >= pc.cells) return;
  const uint u0 = (cell / pc.grid_cols) * pc.cell_rows;
  const uint first = u0 * pc.image_cols + (cell % pc.grid_cols) * pc.cell_cols;

  float n = 0.0, lo = kFloatMax, hi = -kFloatMax;
  vec2 sum = vec2(0.0), carry = vec2(0.0);  // r, intensity
  bool corrupt = false;  // a valid pixel with an intensity beyond kMaxValidIntensity or NaN
  uint idx = first, dv = 0u;
  for (uint p = 0u; p < pc.cell_pixels; ++p) {
    const float r = input_at(idx);
    const float g = input_at(pc.intensity_offset + idx);
    const bool valid = valid_range(r);
    const bool good = valid_intensity(g);
    corrupt = corrupt || (valid && !good);
    n += valid ? 1.0 : 0.0;
    kahan_add(sum.x, carry.x, valid ? r : 0.0);
    kahan_add(sum.y, carry.y, valid && good ? g : 0.0);
    lo = valid ? min(lo, r) : lo;
    hi = valid ? max(hi, r) : hi;
    next_pixel(idx, dv);
  }
  const float mean0 = n > 0.0 ? sum.x / n : 0.0;
  vec2 centred = vec2(0.0), carry2 = vec2(0.0);  // sum z, sum z^2
  idx = first;
  dv = 0u;
  for (uint p = 0u; p < pc.cell_pixels; ++p) {
    const float r = input_at(idx);
    precise float z = valid_range(r) ? r - mean0 : 0.0;
    precise float z2 = z * z;
    kahan_add(centred.x, carry2.x, z);
    kahan_add(centred.y, carry2.y, z2);
    next_pixel(idx, dv);
  }
  stats[cell] = make_stats(n, sum.x, corrupt ? quiet_nan() : sum.y, lo, hi, centred);
}
