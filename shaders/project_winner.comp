#version 450
#extension GL_GOOGLE_include_directive : require
// Projection pass 3, one invocation per point: among the points of a pixel at its least
// range, the lowest index wins (atomicMin), as the host's first-of-the-nearest rule.
#include "projection.glsl"

void main() {
  const uint i = invocation_index();
  if (i >= pc.points) return;
  const int code = codes[i];
  if (code >= 0 && point_range[i] == best[code]) atomicMin(winner[code], i);
}
