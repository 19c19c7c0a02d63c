// Declarations the four projection passes share (project_points, project_insert,
// project_winner, project_image): their buffers, push constants and the unfolded invocation
// index. Double precision for ranges and pixel coordinates, as the host's definition; the
// device needs shaderFloat64 (without it the host projects).
#define LIDARQ_FLOAT64 1
#include "shader_config.h"
#include "float_bits.glsl"

layout(local_size_x = kProjectWorkgroupSize) in;

layout(push_constant) uniform Push { ProjectConstants pc; };

layout(std430, binding = kProjBindingPoints) readonly buffer Points { float points[]; };
layout(std430, binding = kProjBindingCodes) buffer Codes { int codes[]; };
layout(std430, binding = kProjBindingRanges) buffer Ranges { uint point_range[]; };
layout(std430, binding = kProjBindingBest) buffer Best { uint best[]; };
layout(std430, binding = kProjBindingWinner) buffer Winner { uint winner[]; };
layout(std430, binding = kProjBindingImage) buffer Image { float image[]; };
layout(std430, binding = kProjBindingFeedback) buffer Feedback { uint feedback[]; };
layout(std430, binding = kProjBindingResolved) readonly buffer Resolved { uvec4 resolved[]; };
layout(std430, binding = kProjBindingEdges) readonly buffer Edges { double edges[]; };

// Group counts beyond maxComputeWorkGroupCount[0] are folded into y.
uint invocation_index() {
  return (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * kProjectWorkgroupSize +
         gl_LocalInvocationID.x;
}
