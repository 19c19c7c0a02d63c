#version 450
// Does nothing: the benchmark times a submission of it to learn the fixed cost of a dispatch,
// a barrier and a fence wait on the device (bench/README.md).
#extension GL_GOOGLE_include_directive : require
#define LIDARQ_SUBGROUP_REDUCE 0
#include "common.glsl"

void main() {}
