#version 430
// Per-map derivative textures: dG/dx, dG/dy (central / one-sided differences) and gpstep's delta.
// numpy twins: toolkit.raster.steps.map_derivatives and delta_texture. DELTA_KIND 0: eq. 3a, 1: grad.
#ifndef DELTA_KIND
#define DELTA_KIND 0
#endif
layout(local_size_x = 16, local_size_y = 16) in;
layout(std430, binding = 0) readonly buffer MapBuf { vec4 map_px[]; };      // G.xyz, valid
layout(std430, binding = 1) writeonly buffer Deriv { vec4 deriv[]; };      // (dGx, delta), (dGy, 0)
layout(std430, binding = 2) writeonly buffer PixG { vec4 pixg[]; };       // (G, delta; -1 where invalid), tile-major
uniform ivec2 size;  // (W, H)
uniform int tile;    // the rasterizer's fine tile (px) and tiles a row: pixg holds a tile's pixels together
uniform int tiles_x;

vec3 d_axis(ivec2 p, ivec2 step, vec3 g, bool ok, int n, int coord) {
    bool vp = coord + 1 < n && map_px[(p.y + step.y) * size.x + p.x + step.x].w > 0.5;
    bool vm = coord - 1 >= 0 && map_px[(p.y - step.y) * size.x + p.x - step.x].w > 0.5;
    if (!ok) return vec3(0.0);
    vec3 gp = vp ? map_px[(p.y + step.y) * size.x + p.x + step.x].xyz : vec3(0.0);
    vec3 gm = vm ? map_px[(p.y - step.y) * size.x + p.x - step.x].xyz : vec3(0.0);
    if (vp && vm) return 0.5 * (gp - gm);
    if (vp) return gp - g;
    if (vm) return g - gm;
    return vec3(0.0);
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= size.x || p.y >= size.y) return;
    int i = p.y * size.x + p.x;
    vec4 m = map_px[i];
    bool ok = m.w > 0.5;
    vec3 dx = d_axis(p, ivec2(1, 0), m.xyz, ok, size.x, p.x);
    vec3 dy = d_axis(p, ivec2(0, 1), m.xyz, ok, size.y, p.y);
#if DELTA_KIND == 0
    vec3 fw = abs(dx) + abs(dy);
    float den = max(fw.x, max(fw.y, fw.z));
#else
    float den = sqrt(0.5 * (dot(dx, dx) + dot(dy, dy)));
#endif
    float delta = (ok && den > 0.0) ? 1.0 / den : 0.0;
    deriv[2 * i] = vec4(dx, delta);
    deriv[2 * i + 1] = vec4(dy, 0.0);
    // what the bstep and gpstep tests read (with the miter mask): one vec4 a pixel, not three
    // in tile-major order (a tile's pixels row by row, then the next tile): the raster workgroup of a
    // tile reads tile * tile * 16 contiguous bytes, not tile rows a map row apart
    int t = (p.y / tile) * tiles_x + p.x / tile;
    pixg[t * tile * tile + (p.y % tile) * tile + p.x % tile] = vec4(m.xyz, ok ? delta : -1.0);
}
