#version 430
// Self-test of the shader loader: adds vstk_test_offset() to every element of a buffer.
#include "gl/test_offset.glsl"
#include "gl/test_offset.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) buffer Data { float v[]; };
void main() { v[gl_GlobalInvocationID.x] += vstk_test_offset(); }
