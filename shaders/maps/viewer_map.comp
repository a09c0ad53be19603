#version 430
// One pass per projector: viewer map v = normalize(S - O) W' and the brightness mask q / q_max.
#include "maps/viewer.glsl"
#ifndef VSTK_LOCAL_X
#define VSTK_LOCAL_X 16
#define VSTK_LOCAL_Y 16
#endif
layout(local_size_x = VSTK_LOCAL_X, local_size_y = VSTK_LOCAL_Y) in;

layout(rgba32f, binding = 0) readonly uniform image2D u_world;       // S.xyz, path length (> 0 where lit)
layout(rgba32f, binding = 1) readonly uniform image2D u_normal_cos;  // n.xyz, incidence cosine
layout(rgba32f, binding = 2) writeonly uniform image2D u_map;        // v.xyz, valid
layout(r32f, binding = 3) writeonly uniform image2D u_bright;        // brightness in [0, 1]

uniform vec3 u_eye;
uniform mat3 u_rotation;     // W' (row vector times matrix)
uniform bool u_use_normal;
uniform bool u_inverse_square;
uniform bool u_incidence;
uniform float u_vignetting;
uniform float u_min_cos;
uniform float u_q_max;
uniform vec2 u_principal;    // pixels, picture corner at (0, 0)
uniform float u_half_diag2;  // (W^2 + H^2) / 4
uniform ivec2 u_size;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= u_size.x || p.y >= u_size.y) return;
    vec4 s = imageLoad(u_world, p);
    vec4 v = vec4(0.0);
    float b = 0.0;
    if (s.w > 0.0) {
        vec4 nc = imageLoad(u_normal_cos, p);
        v = vstk_viewer_dir(s.xyz, u_eye, nc.xyz, u_use_normal);
        v.xyz = v.xyz * u_rotation;
        vec2 uv = vec2(p) + 0.5 - u_principal;
        float rho2 = dot(uv, uv) / u_half_diag2;
        float q = vstk_brightness_q(s.w, nc.w, rho2, u_inverse_square, u_incidence, u_vignetting, u_min_cos);
        b = clamp(q / u_q_max, 0.0, 1.0);
    }
    imageStore(u_map, p, v);
    imageStore(u_bright, p, vec4(b));
}
