#version 450
#extension GL_GOOGLE_include_directive : require
// Projection pass 2, one invocation per point the host resolved: its code and range by the
// definition, and its range into its pixel, as pass 1 does for the points it decided.
#include "projection.glsl"

void main() {
  const uint j = invocation_index();
  if (j >= pc.resolved) return;
  const uvec4 r = resolved[j];
  const int code = int(r.y);
  codes[r.x] = code;
  if (code < 0) return;
  point_range[r.x] = r.z;
  atomicMin(best[code], r.z);
}
