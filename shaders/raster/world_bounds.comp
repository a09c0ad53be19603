#version 430
// Per viewer move, O(tiles): the binning bounds of a world-position map seen from the eye, from the
// bounds of each tile's surface points computed once per bake (toolkit/raster/map_input.py
// world_tile_bounds, world_tile_corner_input). float64 numpy twins: world_cones, world_corners.
// CORNERS 0: one binning level's tile cones, for the three ramp margins (the layout of tile_cones.comp):
//   axis normalize(C - O), half-angle asin(R / |C - O|) + 1e-5 + margin * pmax with
//   pmax = dS / (|C - O| - R - dS); pi where the eye is that near or the cone reaches 90 deg; -1 unlit.
// CORNERS 1: the finest tiles' corner bounds and edge planes (the layout of tile_corners.comp).
#include "projection/common.glsl"
#ifndef CORNERS
#define CORNERS 0
#endif
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Bounds { vec4 bounds[]; };   // (C, R), (dS, lit, 0, 0)
#if CORNERS
layout(std430, binding = 1) readonly buffer CornerIn { vec4 cin[]; };    // (S00, eps_S), (S10, ok), (S01, 0), (S11, 0)
layout(std430, binding = 2) writeonly buffer Corners { vec4 corners[]; };
#else
layout(std430, binding = 2) writeonly buffer ConesMiter { vec4 cones_miter[]; };
layout(std430, binding = 3) writeonly buffer ConesPlain { vec4 cones_plain[]; };
layout(std430, binding = 5) writeonly buffer ConesTight { vec4 cones_tight[]; };  // frames of triangles only
uniform vec3 margins;   // (miter margin, plain margin, tight margin) in pixels
#endif
uniform int n_tiles;
uniform vec3 eye_rel;   // the eye relative to the map's origin, metres

#if !CORNERS
void write_cone(int t, vec3 axis, float ang, float pmax, bool lit, bool far_ok, float margin, int set) {
    float g = far_ok ? ang + margin * pmax : 3.14159265358979;
    if (g >= 1.5707963267949) g = 3.14159265358979;
    g = lit ? g : -1.0;
    float gc = clamp(g, 0.0, 3.14159265358979);
    vec4 a = vec4(axis, g), b = vec4(cos(gc), sin(gc), pmax, 0.0);
    if (set == 0) { cones_miter[2 * t] = a; cones_miter[2 * t + 1] = b; }
    else if (set == 1) { cones_plain[2 * t] = a; cones_plain[2 * t + 1] = b; }
    else { cones_tight[2 * t] = a; cones_tight[2 * t + 1] = b; }
}
#endif

void main() {
    int t = int(gl_GlobalInvocationID.x);
    if (t >= n_tiles) return;
    vec4 b0 = bounds[2 * t], b1 = bounds[2 * t + 1];
    vec3 rel = b0.xyz - eye_rel;
    float d = length(rel);
#if !CORNERS
    float r = b0.w, ds = b1.x;
    bool lit = b1.y > 0.5;
    float near = d - r - ds;
    bool far_ok = near > 0.0;
    vec3 axis = d > 0.0 ? rel / d : vec3(0.0);
    float ang = vstk_asin(d > 0.0 ? min(r / d, 1.0) : 1.0) + 1e-5;
    float pmax = far_ok ? min(ds / near, 2.0) : 2.0;
    write_cone(t, axis, ang, pmax, lit, far_ok, margins.x, 0);
    write_cone(t, axis, ang, pmax, lit, far_ok, margins.y, 1);
    write_cone(t, axis, ang, pmax, lit, far_ok, margins.z, 2);
#else
    float dmin = d - b0.w, dmax = d + b0.w;
    vec4 i0 = cin[4 * t], i1 = cin[4 * t + 1], i2 = cin[4 * t + 2], i3 = cin[4 * t + 3];
    float eps_s = i0.w;
    bool ok = i1.w > 0.5;
    vec3 a[4] = vec3[4](i0.xyz - eye_rel, i1.xyz - eye_rel, i2.xyz - eye_rel, i3.xyz - eye_rel);
    vec3 c[4];
    float rmin = 1e30;
    for (int k = 0; k < 4; ++k) {
        float rk = length(a[k]);
        rmin = min(rmin, rk);
        c[k] = rk > 0.0 ? a[k] / rk : vec3(0.0);
    }
    // the corners lie within beta of their mean direction: |sum w_k a_k| >= cos(beta) sum w_k |a_k|
    vec3 u = c[0] + c[1] + c[2] + c[3];
    float lu = length(u);
    u = lu > 0.0 ? u / lu : vec3(0.0);
    float cosb = min(min(dot(c[0], u), dot(c[1], u)), min(dot(c[2], u), dot(c[3], u)));
    float den = rmin > 0.0 ? cosb - eps_s / rmin : -1.0;
    bool usable = ok && dmin > 0.0 && rmin > 0.0 && den > 0.5;
    float eps = usable ? max(1.0 / den - 1.0, eps_s / (rmin + eps_s)) + eps_s / dmin + 2e-6 : 8.0;
    corners[8 * t] = vec4(c[0], eps);
    corners[8 * t + 1] = vec4(c[1], 0.0);
    corners[8 * t + 2] = vec4(c[2], 0.0);
    corners[8 * t + 3] = vec4(c[3], 0.0);
    int ring[4] = int[4](0, 1, 3, 2);  // c00, c10, c11, c01: around the tile
    for (int e = 0; e < 4; ++e) {
        vec3 m = cross(c[ring[e]], c[ring[(e + 1) % 4]]);
        float lm = length(m);
        m = lm > 0.0 ? m / lm : vec3(0.0);
        float lo = min(min(dot(c[0], m), dot(c[1], m)), min(dot(c[2], m), dot(c[3], m)));
        float hi = max(max(dot(c[0], m), dot(c[1], m)), max(dot(c[2], m), dot(c[3], m)));
        if (-lo > hi) m = -m;
        float lw = min(min(dot(a[0], m), dot(a[1], m)), min(dot(a[2], m), dot(a[3], m))) - eps_s;
        float lim = (lw < 0.0 ? lw / max(dmin, 1e-30) : lw / max(dmax, 1e-30)) - 2e-6;
        bool good = ok && lm > 1e-7 && dmin > 0.0;
        corners[8 * t + 4 + e] = vec4(m, good ? lim : -2.0);
    }
#endif
}
