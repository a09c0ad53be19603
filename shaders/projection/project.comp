#version 430
// Project u_count directions (SSBO 0, vec4 xyz) to picture coordinates (SSBO 1, vec4 (s, t, valid, 0)).
#include "projection/models.glsl"

layout(local_size_x = 64) in;
layout(std430, binding = 0) buffer In { vec4 dirs[]; };
layout(std430, binding = 1) buffer Out { vec4 st[]; };

uniform int u_count;
uniform int u_model;
uniform vec4 u_p[4];

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= u_count) return;
    vec4 p[4] = u_p;
    st[i] = vec4(vstk_project(u_model, dirs[i].xyz, p), 0.0);
}
