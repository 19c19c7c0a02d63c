#version 450
// Pass 1 with one invocation per cell (cells of at most kLaneMaxPixels pixels): cell_stats'
// sums without its workgroup of invocations and barriers per cell, which lavapipe pays for
// dearly when cells are many and small. Compensated (Kahan) sums keep the digits the
// workgroup tree kept.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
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

// The image index of the pixel `step` after `idx` in the cell's row-major order (`step`
// divides the cell's width); `dv` is its column. One flat loop over the cell's pixels, not
// rows x columns: lavapipe counts every loop trip of an invocation against one budget
// (shader_config.h), the outer loop's too.
void next_pixels(inout uint idx, inout uint dv, uint step) {
  dv += step;
  idx += step;
  const bool wrap = dv == pc.cell_cols;
  dv = wrap ? 0u : dv;
  idx = wrap ? idx + (pc.image_cols - pc.cell_cols) : idx;
}

// What the first pass sums over a cell's valid pixels.
struct Sums {
  float n, lo, hi;
  vec2 sum, carry;  // r, intensity
  bool corrupt;     // a valid pixel with an intensity beyond kMaxValidIntensity or NaN
};

void add_pixel(inout Sums s, float r, float g) {
  const bool valid = valid_range(r);
  const bool good = valid_intensity(g);
  s.corrupt = s.corrupt || (valid && !good);
  s.n += valid ? 1.0 : 0.0;
  kahan_add(s.sum.x, s.carry.x, valid ? r : 0.0);
  kahan_add(s.sum.y, s.carry.y, valid && good ? g : 0.0);
  s.lo = valid ? min(s.lo, r) : s.lo;
  s.hi = valid ? max(s.hi, r) : s.hi;
}

void add_centred(inout vec2 centred, inout vec2 carry, float r, float mean0) {
  precise float z = valid_range(r) ? r - mean0 : 0.0;
  precise float z2 = z * z;
  kahan_add(centred.x, carry.x, z);
  kahan_add(centred.y, carry.y, z2);
}

void main() {
  const uint cell = group_index() * WG_SIZE + gl_LocalInvocationID.x;
  if (cell >= pc.cells) return;
  const uint u0 = (cell / pc.grid_cols) * pc.cell_rows;
  const uint first = u0 * pc.image_cols + (cell % pc.grid_cols) * pc.cell_cols;

  Sums s;
  s.n = 0.0;
  s.lo = kFloatMax;
  s.hi = -kFloatMax;
  s.sum = vec2(0.0);
  s.carry = vec2(0.0);
  s.corrupt = false;
  vec2 centred = vec2(0.0), carry2 = vec2(0.0);  // sum z, sum z^2
  // kInputsQuads: image and cell widths are multiples of 4, so every 4 pixels of a cell row
  // are one R32G32B32A32 texel (a quarter of the fetches, the same order of sums).
  const bool quads = INPUT_PATH == kInputsQuads;
  const uint step = quads ? 4u : 1u;
  const uint trips = pc.cell_pixels / step;
  uint idx = first, dv = 0u;
  for (uint p = 0u; p < trips; ++p) {
    if (quads) {
      const vec4 r = texelFetch(input_quads, int(idx / 4u));
      const vec4 g = texelFetch(input_quads, int((pc.intensity_offset + idx) / 4u));
      [[unroll]] for (uint e = 0u; e < 4u; ++e) add_pixel(s, r[e], g[e]);
    } else {
      add_pixel(s, input_at(idx), input_at(pc.intensity_offset + idx));
    }
    next_pixels(idx, dv, step);
  }
  const float mean0 = s.n > 0.0 ? s.sum.x / s.n : 0.0;
  idx = first;
  dv = 0u;
  for (uint p = 0u; p < trips; ++p) {
    if (quads) {
      const vec4 r = texelFetch(input_quads, int(idx / 4u));
      [[unroll]] for (uint e = 0u; e < 4u; ++e) add_centred(centred, carry2, r[e], mean0);
    } else {
      add_centred(centred, carry2, input_at(idx), mean0);
    }
    next_pixels(idx, dv, step);
  }
  stats[cell] = make_stats(s.n, s.sum.x, s.corrupt ? quiet_nan() : s.sum.y, s.lo, s.hi, centred);
}
