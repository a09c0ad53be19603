#version 430
// Fragment variant of maps/viewer_map.comp: one full-screen pass, same inputs and outputs (the full
// map + brightness recompute; the per-move update is maps/viewer_map_only.frag).
#include "maps/viewer.glsl"
layout(binding = 0) uniform sampler2D u_world;       // S.xyz, path length (> 0 where lit)
layout(binding = 1) uniform sampler2D u_normal_cos;  // n.xyz, incidence cosine
layout(location = 0) out vec4 out_map;
layout(location = 1) out vec4 out_bright;

uniform vec3 u_eye;
uniform mat3 u_rotation;
uniform bool u_use_normal;
uniform bool u_inverse_square;
uniform bool u_incidence;
uniform float u_vignetting;
uniform float u_min_cos;
uniform float u_q_max;
uniform vec2 u_principal;
uniform float u_half_diag2;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);   // row index = array row (rows are uploaded and read in order)
    vec4 s = texelFetch(u_world, p, 0);
    vec4 v = vec4(0.0);
    float b = 0.0;
    if (s.w > 0.0) {
        vec4 nc = texelFetch(u_normal_cos, p, 0);
        v = vstk_viewer_dir(s.xyz, u_eye, nc.xyz, u_use_normal);
        v.xyz = v.xyz * u_rotation;
        vec2 uv = vec2(p) + 0.5 - u_principal;
        float rho2 = dot(uv, uv) / u_half_diag2;
        float q = vstk_brightness_q(s.w, nc.w, rho2, u_inverse_square, u_incidence, u_vignetting, u_min_cos);
        b = clamp(q / u_q_max, 0.0, 1.0);
    }
    out_map = v;
    out_bright = vec4(b);
}
