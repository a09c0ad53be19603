#version 430
// Bounding cones of one binning level's tiles, from the map and its derivatives (map_prep.comp), on the
// GPU: one invocation per tile. numpy twin: toolkit/raster/binning.py tile_cones (float64).
// Per tile: axis = normalize(sum of the valid directions); half-angle = the largest angle from the axis
// (vstk_atan2 of |axis x G| and axis . G: exact near 0, unlike acos in float32) + 1e-5 (float32 slack)
// + margin * the tile's largest pixel angle; -1: no valid pixel; pi: spread over a hemisphere.
// Written for the three ramp margins (MARGIN_MITER_PX, MARGIN_PX, MARGIN_TIGHT_PX) into three buffers of 2 vec4 a tile:
// (axis, half-angle), (cos, sin of the half-angle, max pixel angle, 0).
// One workgroup of 64 invocations per tile, each taking every 64th pixel, reduced in shared memory:
// llvmpipe stops a shader invocation after 65535 loop iterations in all (its loop limiter counts every
// loop of the invocation), so one invocation must never walk a 128 x 128 or larger tile alone.
// SERIAL (tiles of up to SERIAL_CONE_PX = 128 pixels a side, gl_raster.py): one invocation per tile
// instead, cheaper for small tiles (llvmpipe's workgroup barriers are costly).
// MERGE: a coarser level from the cones of the one below (one invocation per tile over its coarse x
// coarse children, O(tiles), not O(pixels)): axis = normalize(sum of the lit children's axes),
// half-angle = max over them of (angle between the axes + the child's) + 1e-5: a bound, by the
// triangle inequality on the sphere, of every direction the child cones hold (looser than the
// pixels' own cone by the children's misalignment); the largest pixel angle is the children's; a
// spread child spreads the tile. numpy twin: toolkit/raster/binning.py merge_cones.
// The second vec4's w holds the half-angle before the margin (what a merge starts from).
#include "projection/common.glsl"
#ifndef SERIAL
#define SERIAL 0
#endif
#ifndef MERGE
#define MERGE 0
#endif
#define NT 64
layout(local_size_x = NT) in;
layout(std430, binding = 0) readonly buffer MapBuf { vec4 map_px[]; };
layout(std430, binding = 1) readonly buffer Deriv { vec4 deriv[]; };
layout(std430, binding = 2) writeonly buffer ConesMiter { vec4 cones_miter[]; };
layout(std430, binding = 3) writeonly buffer ConesPlain { vec4 cones_plain[]; };
layout(std430, binding = 5) writeonly buffer ConesTight { vec4 cones_tight[]; };  // frames of triangles only
#if MERGE
layout(std430, binding = 4) readonly buffer ConesBelow { vec4 cones_below[]; };  // the finer level (miter)
uniform ivec2 ntiles_below;  // its (tx, ty)
uniform int coarse;          // children a side
#endif
uniform ivec2 size;     // map (W, H)
uniform int tile;       // tile size in pixels
uniform ivec2 ntiles;   // (tx, ty)
uniform vec3 margins;   // (miter margin, plain margin, tight margin) in pixels
#if !SERIAL
shared vec4 red_s[NT];  // (sum of directions, count)
shared float red_p[NT]; // max squared pixel angle, then max angle
#endif

void write_cone(int t, vec3 axis, float ang, float pmax, bool empty, bool spread, float margin, int set) {
    float g = empty ? -1.0 : (spread ? 3.14159265358979 : ang + margin * pmax);
    if (!empty && g >= 1.5707963267949) g = 3.14159265358979;
    float gc = clamp(g, 0.0, 3.14159265358979);
    float raw = empty ? -1.0 : (spread ? 3.14159265358979 : ang);
    vec4 a = vec4(axis, g), b = vec4(cos(gc), sin(gc), pmax, raw);
    if (set == 0) { cones_miter[2 * t] = a; cones_miter[2 * t + 1] = b; }
    else if (set == 1) { cones_plain[2 * t] = a; cones_plain[2 * t + 1] = b; }
    else { cones_tight[2 * t] = a; cones_tight[2 * t + 1] = b; }
}

#if MERGE
void main() {
    int t = int(gl_GlobalInvocationID.x);
    if (t >= ntiles.x * ntiles.y) return;
    int ty = t / ntiles.x, tx = t - ty * ntiles.x;
    int cx1 = min((tx + 1) * coarse, ntiles_below.x), cy1 = min((ty + 1) * coarse, ntiles_below.y);
    vec3 s = vec3(0.0);
    float cnt = 0.0, pmax = 0.0;
    bool spread = false;
    for (int cy = ty * coarse; cy < cy1; ++cy) {
        for (int cx = tx * coarse; cx < cx1; ++cx) {
            int c = cy * ntiles_below.x + cx;
            vec4 a = cones_below[2 * c], b = cones_below[2 * c + 1];
            if (b.w < 0.0) continue;  // no lit pixel
            spread = spread || b.w >= 3.14159;
            s += a.xyz;
            cnt += 1.0;
            pmax = max(pmax, b.z);
        }
    }
    float ls = length(s);
    vec3 axis = ls > 0.0 ? s / ls : vec3(0.0);
    spread = spread || ls <= 1e-6 * max(cnt, 1.0);
    float ang = 0.0;
    if (!spread) {
        for (int cy = ty * coarse; cy < cy1; ++cy) {
            for (int cx = tx * coarse; cx < cx1; ++cx) {
                int c = cy * ntiles_below.x + cx;
                vec4 a = cones_below[2 * c], b = cones_below[2 * c + 1];
                if (b.w >= 0.0) ang = max(ang, vstk_atan2(length(cross(axis, a.xyz)), dot(axis, a.xyz)) + b.w);
            }
        }
        spread = ang >= 3.14159;
    }
    write_cone(t, axis, ang + 1e-5, pmax, cnt == 0.0, spread, margins.x, 0);
    write_cone(t, axis, ang + 1e-5, pmax, cnt == 0.0, spread, margins.y, 1);
    write_cone(t, axis, ang + 1e-5, pmax, cnt == 0.0, spread, margins.z, 2);
}
#elif SERIAL
// small tiles: one invocation per tile walks its pixels (2 x tile^2 iterations, far below the limit)
void main() {
    int t = int(gl_GlobalInvocationID.x);
    if (t >= ntiles.x * ntiles.y) return;
    int ty = t / ntiles.x, tx = t - ty * ntiles.x;
    int x0 = tx * tile, y0 = ty * tile;
    int x1 = min(x0 + tile, size.x), y1 = min(y0 + tile, size.y);
    vec3 s = vec3(0.0);
    float cnt = 0.0, pmax2 = 0.0;
    for (int y = y0; y < y1; ++y) {
        for (int x = x0; x < x1; ++x) {
            int i = y * size.x + x;
            vec4 m = map_px[i];
            if (m.w > 0.5) {
                s += m.xyz;
                cnt += 1.0;
                vec3 dx = deriv[2 * i].xyz, dy = deriv[2 * i + 1].xyz;
                pmax2 = max(pmax2, max(dot(dx, dx), dot(dy, dy)));
            }
        }
    }
    float ls = length(s);
    vec3 axis = ls > 0.0 ? s / ls : vec3(0.0);
    float ang = 0.0;
    for (int y = y0; y < y1; ++y) {
        for (int x = x0; x < x1; ++x) {
            vec4 m = map_px[y * size.x + x];
            if (m.w > 0.5) ang = max(ang, vstk_atan2(length(cross(axis, m.xyz)), dot(axis, m.xyz)));
        }
    }
    bool spread = ls <= 1e-6 * max(cnt, 1.0);
    float pmax = sqrt(pmax2);
    write_cone(t, axis, ang + 1e-5, pmax, cnt == 0.0, spread, margins.x, 0);
    write_cone(t, axis, ang + 1e-5, pmax, cnt == 0.0, spread, margins.y, 1);
    write_cone(t, axis, ang + 1e-5, pmax, cnt == 0.0, spread, margins.z, 2);
}
#else
void main() {
    int t = int(gl_WorkGroupID.x);
    int lid = int(gl_LocalInvocationID.x);
    int ty = t / ntiles.x, tx = t - ty * ntiles.x;
    int x0 = tx * tile, y0 = ty * tile;
    int w = min(x0 + tile, size.x) - x0, h = min(y0 + tile, size.y) - y0;
    int npx = w * h;
    vec3 s = vec3(0.0);
    float cnt = 0.0, pmax2 = 0.0;
    for (int k = lid; k < npx; k += NT) {
        int i = (y0 + k / w) * size.x + x0 + k % w;
        vec4 m = map_px[i];
        if (m.w > 0.5) {
            s += m.xyz;
            cnt += 1.0;
            vec3 dx = deriv[2 * i].xyz, dy = deriv[2 * i + 1].xyz;
            pmax2 = max(pmax2, max(dot(dx, dx), dot(dy, dy)));
        }
    }
    red_s[lid] = vec4(s, cnt);
    red_p[lid] = pmax2;
    barrier();
    for (int stride = NT / 2; stride > 0; stride /= 2) {
        if (lid < stride) {
            red_s[lid] += red_s[lid + stride];
            red_p[lid] = max(red_p[lid], red_p[lid + stride]);
        }
        barrier();
    }
    vec4 tot = red_s[0];
    float pmax = sqrt(red_p[0]);
    barrier();
    float ls = length(tot.xyz);
    vec3 axis = ls > 0.0 ? tot.xyz / ls : vec3(0.0);
    float ang = 0.0;
    for (int k = lid; k < npx; k += NT) {
        vec4 m = map_px[(y0 + k / w) * size.x + x0 + k % w];
        if (m.w > 0.5) ang = max(ang, vstk_atan2(length(cross(axis, m.xyz)), dot(axis, m.xyz)));
    }
    red_p[lid] = ang;
    barrier();
    for (int stride = NT / 2; stride > 0; stride /= 2) {
        if (lid < stride) red_p[lid] = max(red_p[lid], red_p[lid + stride]);
        barrier();
    }
    if (lid != 0) return;
    ang = red_p[0] + 1e-5;
    bool empty = tot.w == 0.0;
    bool spread = ls <= 1e-6 * max(tot.w, 1.0);
    write_cone(t, axis, ang, pmax, empty, spread, margins.x, 0);
    write_cone(t, axis, ang, pmax, empty, spread, margins.y, 1);
    write_cone(t, axis, ang, pmax, empty, spread, margins.z, 2);
}
#endif
