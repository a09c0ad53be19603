#version 430
// Hierarchical binning, one level: one invocation per child tile walks its parent tile's ordered list
// and keeps the primitives whose cap meets the child tile's cone, order preserved (no atomics, no
// barriers). Run twice: coarse (numpy) -> mid -> fine tiles.
#include "raster/binning.glsl"
#define PRIM_NQ 16
layout(local_size_x = 64) in;
layout(std430, binding = 2) readonly buffer Prims { vec4 prim[]; };
layout(std430, binding = 3) readonly buffer Cones { vec4 cones[]; };       // child tile cones
layout(std430, binding = 4) readonly buffer PBin { vec4 pbin[]; };
layout(std430, binding = 5) readonly buffer ParentLists { int plist[]; };
layout(std430, binding = 6) readonly buffer ParentRec { ivec2 parent[]; };  // (offset, count)
layout(std430, binding = 12) writeonly buffer ChildLists { int clist[]; };
layout(std430, binding = 13) buffer ChildRec { ivec2 child[]; };            // (offset preset, count)
// TEXFETCH 1: the per-entry reads (parent list, binning record, edge normals) through buffer textures
// viewing the same buffers (toolkit/gl/buffer_texture.py: llvmpipe fetches texels without a per-lane
// loop); 0: the SSBOs
#ifndef TEXFETCH
#define TEXFETCH 0
#endif
#if TEXFETCH
layout(binding = 5) uniform samplerBuffer t_prim;
layout(binding = 6) uniform samplerBuffer t_pbin;
layout(binding = 7) uniform isamplerBuffer t_plist;
#define PLIST(k) texelFetch(t_plist, k).x
#define PBIN(p) texelFetch(t_pbin, p)
#define PRIM(i) texelFetch(t_prim, i)
#else
#define PLIST(k) plist[k]
#define PBIN(p) pbin[p]
#define PRIM(i) prim[i]
#endif
uniform int n_child;
uniform int child_x;
uniform int parent_x;
uniform int factor;
uniform int edge_test;  // the finest level: also drop the triangles whose edges keep the cone out

void main() {
    // invocations in parent-major order: the factor^2 children of one parent are neighbouring lanes,
    // so a SIMD group walks the lists of few parents (its loop runs as long as the longest of them)
    // and their lanes read the same entries (mirror-dome benchmark frame: 38 -> 29 ms of binning,
    // fisheye 16 -> 13 ms, against one invocation per child in row-major order)
    int id = int(gl_GlobalInvocationID.x);
    int nc = factor * factor;
    int pi = id / nc, c = id % nc;
    int tx = (pi % parent_x) * factor + c % factor, ty = (pi / parent_x) * factor + c / factor;
    if (tx >= child_x || ty * child_x + tx >= n_child) return;
    int f = ty * child_x + tx;
    ivec2 pr = parent[pi];
    vec4 t0 = cones[2 * f], t1 = cones[2 * f + 1];
    int off = child[f].x;
    int n = 0;
    if (t0.w >= 0.0) {
        for (int k = pr.x; k < pr.x + pr.y; ++k) {
            int p = PLIST(k);
            vec4 pb = PBIN(p);
            bool keep = vs_cone_cap_overlap(t0, t1, pb);
            if (keep && edge_test != 0 && pb.w >= 0.0) {  // a triangle
                int b = p * PRIM_NQ;
                keep = vs_cone_edges_overlap(t0, t1, PRIM(b + 1).xyz, PRIM(b + 2).xyz, PRIM(b + 3).xyz);
            }
            if (keep) clist[off + n++] = p;
        }
    }
    child[f].y = n;
}
