#version 450
#extension GL_GOOGLE_include_directive : require
// Projection pass 4, one invocation per pixel: the winner's range and intensity, or zeros
// (no return); counts the pixels filled.
#include "projection.glsl"

shared uint group_filled;

void main() {
  if (gl_LocalInvocationID.x == 0u) group_filled = 0u;
  barrier();
  const uint p = invocation_index();
  const uint pixels = pc.rows * pc.cols;
  if (p < pixels) {
    const uint w = winner[p];
    const bool hit = w != 0xffffffffu;
    image[p] = hit ? uintBitsToFloat(best[p]) : 0.0;
    image[pixels + p] = hit && pc.has_intensity != 0u ? points[3u * pc.points + w] : 0.0;
    if (hit) atomicAdd(group_filled, 1u);
  }
  barrier();
  if (gl_LocalInvocationID.x == 0u && group_filled != 0u)
    atomicAdd(feedback[kFeedbackFilled], group_filled);
}
