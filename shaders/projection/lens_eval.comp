#version 430
// Evaluate the lens functions on u_count inputs (SSBO 0: vec4) into SSBO 1 (vec4):
// u_op 0 distort, 1 undistort (xy -> (xy, valid)), 2 Kannala–Brandt project (xyz -> (uv, valid)),
// 3 Kannala–Brandt unproject (uv -> (xyz, valid)). u_model: 0 OpenCV, 1 seed.
#include "projection/distortion.glsl"
#include "projection/kannala_brandt.glsl"

layout(local_size_x = 64) in;
layout(std430, binding = 0) buffer In { vec4 src[]; };
layout(std430, binding = 1) buffer Out { vec4 dst[]; };

uniform int u_count;
uniform int u_op;
uniform int u_model;
uniform vec4 u_c[3];

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= u_count) return;
    vec4 c[3] = u_c;
    vec4 a = src[i];
    if (u_op == 0) dst[i] = vec4(vstk_distort(u_model, a.xy, c), 0.0);
    else if (u_op == 1) dst[i] = vec4(vstk_undistort(u_model, a.xy, c), 0.0);
    else if (u_op == 2) dst[i] = vec4(vstk_kb_project(a.xyz, c), 0.0);
    else dst[i] = vstk_kb_unproject(a.xy, c);
}
