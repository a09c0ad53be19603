#version 430
// Hierarchical binning, one level: one invocation per parent tile walks the parent's ordered list once
// and appends each primitive to the lists of those of its FACTOR x FACTOR child tiles whose cone the
// primitive's cap meets, order preserved (no atomics, no barriers). Run once per level below the top
// one (binned in numpy).
#include "raster/binning.glsl"
#define PRIM_NQ 16
#ifndef BIN_GROUP
#define BIN_GROUP 8  // invocations a workgroup: the first GPU level has few parents (60 at 1280x720): many groups spread over the cores
#endif
layout(local_size_x = BIN_GROUP) in;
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
// the children's cones and corners and the parent records: the per-invocation prologue (before, SSBO
// gathers: most of a sparse frame's finest level)
layout(binding = 13) uniform samplerBuffer t_cones;
layout(binding = 14) uniform samplerBuffer t_corners;
layout(binding = 15) uniform isamplerBuffer t_parent;
#define PLIST(k) texelFetch(t_plist, k).x
#define PBIN(p) texelFetch(t_pbin, p)
#define PRIM(i) texelFetch(t_prim, i)
#define CONE_AT(i) texelFetch(t_cones, i)
#define CORNER_AT(i) texelFetch(t_corners, i)
#define PARENT_AT(i) texelFetch(t_parent, i).xy
#else
#define PLIST(k) plist[k]
#define PBIN(p) pbin[p]
#define PRIM(i) prim[i]
#define CONE_AT(i) cones[i]
#define CORNER_AT(i) corners[i]
#define PARENT_AT(i) parent[i]
#endif
uniform int n_child;
uniform int n_parent;
uniform int child_x;
uniform int parent_x;
#ifndef FACTOR
#define FACTOR 2
#endif
#define NC (FACTOR * FACTOR)
#ifndef EDGE_TEST
#define EDGE_TEST 0  // 1 at the finest level: also drop the triangles whose edges keep the cone out
#endif
// HARD_EDGES 1: the edge test takes the ramp margin only for the ramped edges (vs_cone_edges_overlap_hard);
// ALL_HARD 1: every edge is hard (bstep)
#ifndef HARD_EDGES
#define HARD_EDGES 1
#endif
#ifndef ALL_HARD
#define ALL_HARD 0
#endif
uniform float margin_px;  // the ramp margin the child cones hold, in pixels (binning.MARGIN_*)
// CORNERS 1 (with HARD_EDGES): a hard edge also tests the child's corner bound (tile_corners.comp):
// max_k c_k . n + eps >= 0, tighter than the cone for a tile's square footprint
#ifndef CORNERS
#define CORNERS 0
#endif
#if CORNERS
layout(std430, binding = 16) readonly buffer Corners { vec4 corners[]; };  // child tiles, 8 vec4 each
#endif

void main() {
    // one invocation per parent: each entry of the parent's list is read once for all its children
    // (one invocation per child read it once per child: the reads were most of the binning's time;
    // benchmark frames, mirror dome 18.6 -> ... ms)
    int pi = int(gl_GlobalInvocationID.x);
    if (pi >= n_parent) return;
    int px = pi % parent_x, py = pi / parent_x;
    ivec2 pr = PARENT_AT(pi);
    if (pr.y == 0) {  // an empty parent: empty children, without loading their cones and corners (SSBO
        // gathers, lane by lane on llvmpipe: most of a sparse frame's finest level)
        for (int c = 0; c < NC; ++c) {
            int tx = px * FACTOR + c % FACTOR, ty = py * FACTOR + c / FACTOR;
            if (tx < child_x && ty * child_x + tx < n_child) child[ty * child_x + tx].y = 0;
        }
        return;
    }
    vec4 t0[NC], t1[NC];
    int off[NC], cnt[NC], cf[NC];
#if EDGE_TEST && HARD_EDGES
    float lim_hard[NC];
#endif
#if EDGE_TEST && HARD_EDGES && CORNERS
    vec3 k00[NC], k10[NC], k01[NC], k11[NC];
    float keps[NC];
    vec4 kpl[NC * 4];  // the children's edge planes (m, L)
#endif
    for (int c = 0; c < NC; ++c) {
        int tx = px * FACTOR + c % FACTOR, ty = py * FACTOR + c / FACTOR;
        bool in_grid = tx < child_x && ty * child_x + tx < n_child;
        cf[c] = in_grid ? ty * child_x + tx : -1;
        t0[c] = in_grid ? CONE_AT(2 * cf[c]) : vec4(0.0, 0.0, 0.0, -1.0);  // g < 0: keeps nothing
        t1[c] = in_grid ? CONE_AT(2 * cf[c] + 1) : vec4(0.0);
        off[c] = in_grid ? child[cf[c]].x : 0;
        cnt[c] = 0;
#if EDGE_TEST && HARD_EDGES
        lim_hard[c] = vs_hard_edge_limit(t0[c], t1[c], margin_px);
#endif
#if EDGE_TEST && HARD_EDGES && CORNERS
        vec4 a = in_grid ? CORNER_AT(8 * cf[c]) : vec4(0.0, 0.0, 0.0, 8.0);
        k00[c] = a.xyz;
        keps[c] = -1e-6 - a.w;
        k10[c] = in_grid ? CORNER_AT(8 * cf[c] + 1).xyz : vec3(0.0);
        k01[c] = in_grid ? CORNER_AT(8 * cf[c] + 2).xyz : vec3(0.0);
        k11[c] = in_grid ? CORNER_AT(8 * cf[c] + 3).xyz : vec3(0.0);
        for (int e = 0; e < 4; ++e) kpl[c * 4 + e] = in_grid ? CORNER_AT(8 * cf[c] + 4 + e) : vec4(0.0, 0.0, 0.0, -2.0);
#endif
    }
    for (int k = pr.x; k < pr.x + pr.y; ++k) {
        int p = PLIST(k);
        vec4 pb = PBIN(p);
#if EDGE_TEST
        bool tri = pb.w >= 0.0;  // a triangle: its edges are tested too
        int b = p * PRIM_NQ;
        vec3 n1 = PRIM(b + 1).xyz, n2 = PRIM(b + 2).xyz, n3 = PRIM(b + 3).xyz;
#if HARD_EDGES
#if ALL_HARD
        int ramped = 0;
#else
        int sb5 = int(PRIM(b + 5).x);  // bits 0-2 ramped edges, 3-5 far folds (ramped too)
        int ramped = (sb5 | (sb5 >> 3)) & 7;
#endif
#if CORNERS
        // an all-hard triangle masks its own region only: the cone spanned by its vertex directions
        // (vs_tri_vertices); a child whose edge plane has every vertex beyond its bound L is apart
        vec3 w0, w1, w2;
        bool sat = tri && ramped == 0 && vs_tri_vertices(n1, n2, n3, w0, w1, w2);
#if FAT_TEST
        // ramped triangles without sharp corners: the same test with the ramp margin (triangle soups,
        // where every edge is a boundary edge)
        bool fat = tri && ramped != 0 && vs_fat_tri(n1, n2, n3) && vs_tri_vertices(n1, n2, n3, w0, w1, w2);
#endif
#endif
#endif
#endif
        float bb = vs_bin_angle(pb), cb = cos(bb), sb = sin(bb);
        for (int c = 0; c < NC; ++c) {
            bool keep = vs_cone_cap_overlap_cs(t0[c], t1[c], pb.xyz, bb, cb, sb);
#if EDGE_TEST
#if HARD_EDGES
            keep = keep && (!tri || vs_cone_edges_overlap_hard(t0[c], t1[c], lim_hard[c], n1, n2, n3, ramped));
#if CORNERS
#if RAMPED_CORNERS
            keep = keep && (!tri || vs_corner_edges_overlap_ramped(k00[c], k10[c], k01[c], k11[c], keps[c],
                                                                   keps[c] - margin_px * t1[c].z, n1, n2, n3, ramped));
#else
            keep = keep && (!tri || vs_corner_edges_overlap(k00[c], k10[c], k01[c], k11[c], keps[c], n1, n2, n3, ramped));
#endif
            if (keep && sat) keep = !vs_tile_plane_apart(kpl[c * 4], kpl[c * 4 + 1], kpl[c * 4 + 2], kpl[c * 4 + 3], w0, w1, w2);
#if FAT_TEST
            if (keep && fat) keep = !vs_tile_plane_apart_margin(kpl[c * 4], kpl[c * 4 + 1], kpl[c * 4 + 2], kpl[c * 4 + 3],
                                                                w0, w1, w2, margin_px * t1[c].z);
#endif
#endif
#else
            keep = keep && (!tri || vs_cone_edges_overlap(t0[c], t1[c], n1, n2, n3));
#endif
#endif
            if (keep) clist[off[c] + cnt[c]++] = p;
        }
    }
    for (int c = 0; c < NC; ++c)
        if (cf[c] >= 0) child[cf[c]].y = cnt[c];
}
