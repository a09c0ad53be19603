#version 430
// One workgroup per TILE x TILE tile, one invocation per pixel: evaluates the sphere tests of the tile's
// ordered primitive list (from bin_refine.comp) only, so the cost follows the covered pixels.
// HSR: 0 depth test, 1 front-to-back coverage accumulation [F (19)-(20)], 2 sum.
//
// A workgroup handles one chunk of up to CHUNK entries of one tile's list: pass_tiles holds
// (tile, state slot, first entry, entries | last chunk? << 16) per workgroup. The host splits every list into chunks
// of CHUNK (32) and a last chunk of 1, 2, 3, 4, 8, 12, 16, 24 or 32 (a program per CHUNK: padding costs as much as a primitive)
// and dispatches the k-th chunks of all tiles together, in order of k. The workgroup first copies the chunk's test rows into shared memory (one primitive per
// invocation), then every pixel evaluates the chunk in straight-line code (unrolled, no loop): on
// llvmpipe a read at one index for the whole workgroup outside any loop or branch is a single load,
// where the same read in a loop is a per-lane gather (a 15-primitive test loop: 54 ms unrolled, 218 ms
// as a loop, 1280x720, 8x8 tiles).
// A pixel's running state (coverage, nearest fragments) is carried between the passes in `state`.
#ifndef TILE
#define TILE 16
#endif
#ifndef HSR
#define HSR 0
#endif
#ifndef CHUNK
#define CHUNK 16
#endif
#define REC_ROWS 8
shared vec4 s_rec[CHUNK * REC_ROWS];  // the chunk's test rows (rows 0-7 of each record)
shared int s_id[CHUNK];               // their global primitive indices
#define VS_REC(k, row) s_rec[(k) * REC_ROWS + (row)]
// TEXFETCH 1: the per-invocation reads of the map, its derivatives, the list, the staged records and
// the winners' attributes through buffer textures viewing the same buffers
// (toolkit/gl/buffer_texture.py: llvmpipe loads an SSBO element at a per-invocation index lane by
// lane, a texel with vector address arithmetic); 0: the SSBOs
#ifndef TEXFETCH
#define TEXFETCH 0
#endif
#if TEXFETCH
layout(binding = 5) uniform samplerBuffer t_prim;
#define VS_PRIM(i) texelFetch(t_prim, i)
#define MAT_FETCH 1  // the winners' material records through units 10 and 11 (shading/lighting.glsl)
#endif
#include "raster/fragment.glsl"
layout(local_size_x = TILE, local_size_y = TILE) in;
// WORLD 1: a world-position map (raster/map_world.glsl): each pixel's direction formed here from its
// surface point and the eye; the map, derivative and pixg buffers are not read
#ifndef WORLD
#define WORLD 0
#endif
#if !WORLD
layout(std430, binding = 0) readonly buffer MapBuf { vec4 map_px[]; };
layout(std430, binding = 1) readonly buffer Deriv { vec4 deriv[]; };
layout(std430, binding = 3) readonly buffer PixG { vec4 pixg[]; };  // (G, delta; -1 where invalid), tile-major
#endif
layout(std430, binding = 12) readonly buffer FineLists { int flist[]; };
layout(std430, binding = 13) readonly buffer FineOff { ivec2 fine[]; };
layout(std430, binding = 14) readonly buffer PassTiles { ivec4 pass_tiles[]; };  // (tile, state slot, first, n | last << 16)
#if HSR == 0
layout(std430, binding = 15) buffer State { uvec4 state[]; };  // per pixel of a multi-pass tile: (msum, key, id, 0)
#else
layout(std430, binding = 15) buffer State { vec4 state[]; };   // 3 per pixel of a multi-pass tile
#endif
layout(std430, binding = 7) writeonly buffer Out { vec4 outbuf[]; };      // (rgb premultiplied, coverage), (r, id, bA, bB)
layout(std430, binding = 8) writeonly buffer OutN { vec4 outnrm[]; };     // (normal, 0)
uniform ivec2 size;
uniform int tiles_x;
uniform int tile_base;       // this dispatch's entries in pass_tiles start here
#if TEXFETCH
layout(binding = 7) uniform isamplerBuffer t_flist;
layout(binding = 1) uniform isamplerBuffer t_pass;   // pass_tiles
layout(binding = 2) uniform isamplerBuffer t_fine;   // fine
#if HSR == 0
layout(binding = 0) uniform usamplerBuffer t_state;  // state, written by the previous pass
#define STATE0(i) texelFetch(t_state, i)
#else
#define STATE0(i) state[i]
#endif
#define PASS_TILES(i) texelFetch(t_pass, i)
#define FINE(i) texelFetch(t_fine, i).xy
#if !WORLD
layout(binding = 3) uniform samplerBuffer t_map;
layout(binding = 4) uniform samplerBuffer t_deriv;
layout(binding = 6) uniform samplerBuffer t_pixg;
#endif
#define MAP_PX(i) texelFetch(t_map, i)
#define DERIV(i) texelFetch(t_deriv, i)
#define PIXG(i) texelFetch(t_pixg, i)
#define FLIST(i) texelFetch(t_flist, i).x
#define PRIM_ROW(i) VS_PRIM(i)
#else
#define MAP_PX(i) map_px[i]
#define DERIV(i) deriv[i]
#define PIXG(i) pixg[i]
#define FLIST(i) flist[i]
#define PRIM_ROW(i) prim[i]
#define PASS_TILES(i) pass_tiles[i]
#define FINE(i) fine[i]
#define STATE0(i) state[i]
#endif

#if WORLD
#if TEXFETCH
layout(binding = 9) uniform usamplerBuffer t_world;
#define WORLD_PX(i) texelFetch(t_world, i)
#else
layout(std430, binding = 0) readonly buffer WorldBuf { uvec4 world_px[]; };
#define WORLD_PX(i) world_px[i]
#endif
#include "raster/map_world.glsl"
#endif

#if HAS_TRI && !HAS_LINE && !HAS_PARTICLE
#define VS_EVAL vs_frag_tri   // triangles only: no dispatch on the kind
#else
#define VS_EVAL vs_fragment
#endif

// one primitive of the chunk (k: a constant); positions past the chunk's end contribute nothing
#if HSR == 0
// the depth test keeps one key per pixel: the fragment's distance r (>= 0) with the sign bit set where the
// pixel centre is not inside it, so one unsigned minimum finds the nearest fragment that covers the
// centre, else the nearest of all (ties: the first in list order); its edge weights are recomputed
// from the winner's record at the end (two selects a primitive, not ten)
#define VS_STEP(k) { \
    VsRec R = vs_rec(k); \
    bool ins; \
    float r; \
    vec3 ew; \
    float m = VS_EVAL(R, G, d0.xyz, d1.xyz, d0.w, ins, r, ew); \
    int q = s_id[k];  /* read outside any select: one load, not one a lane */ \
    m = (k) < n ? m : 0.0; \
    uint key = (floatBitsToUint(r) & 0x7fffffffu) | (ins ? 0u : 0x80000000u); \
    bool win = m > 0.0 && key < best_key; \
    msum += m; \
    best_key = win ? key : best_key; \
    best = win ? q : best; }
#elif HSR == 1
#define VS_STEP(k) { \
    VsRec R = vs_rec(k); \
    int q = s_id[k]; \
    bool ins; \
    float r; \
    vec3 ew; \
    float m = VS_EVAL(R, G, d0.xyz, d1.xyz, d0.w, ins, r, ew); \
    float w = (k) < n ? min(m, 1.0 - mb) : 0.0; \
    if (w > 0.0) { \
        vec3 c, nn, bary = vs_bary(ew, int(R.q4.w)); \
        vs_fragment_attrs(q, G, r, bary, c, nn); \
        mb += w; cacc += w * c; nacc += w * nn; racc += w * r; \
        if (w > best_w) { best_w = w; best = q; best_b = bary.xy; } \
    } }
#else
#define VS_STEP(k) { \
    VsRec R = vs_rec(k); \
    int q = s_id[k]; \
    bool ins; \
    float r; \
    vec3 ew; \
    float m = VS_EVAL(R, G, d0.xyz, d1.xyz, d0.w, ins, r, ew); \
    m = (k) < n ? m : 0.0; \
    if (m > 0.0) { \
        vec3 c, nn, bary = vs_bary(ew, int(R.q4.w)); \
        vs_fragment_attrs(q, G, r, bary, c, nn); \
        mb += m; cacc += m * c; nacc += m * nn; racc += m * r; \
        if (m > best_w) { best_w = m; best = q; best_b = bary.xy; } \
    } }
#endif
#define VS_STEP4(b) VS_STEP(b) VS_STEP(b + 1) VS_STEP(b + 2) VS_STEP(b + 3)
#define VS_STEP16(b) VS_STEP4(b) VS_STEP4(b + 4) VS_STEP4(b + 8) VS_STEP4(b + 12)

void main() {
    ivec4 entry = PASS_TILES(tile_base + int(gl_WorkGroupID.x));
    int tile = entry.x;
    ivec2 pxy = ivec2(tile % tiles_x, tile / tiles_x) * TILE + ivec2(gl_LocalInvocationID.xy);
    // every invocation stays to the barrier; pixels past the map's edge only stage
    bool in_map = pxy.x < size.x && pxy.y < size.y;
    int pix = pxy.y * size.x + pxy.x;
#if WORLD
    bool valid;
    vec3 G;
    vec4 d0, d1;
    vs_world_pixel(pxy, in_map, valid, G, d0, d1);
#elif (STEP == 2 || (STEP == 0 && !HAS_LINE)) && MITER
    // gpstep, and bstep without lines (their width is in pixels by the derivatives), with the miter
    // mask read the direction and delta only: one vec4 a pixel
    vec4 pg = PIXG(tile * TILE * TILE + int(gl_LocalInvocationIndex));  // tile-major; -1 past the map's edge
    bool valid = pg.w >= 0.0;
    vec3 G = pg.xyz;
    vec4 d0 = vec4(0.0, 0.0, 0.0, max(pg.w, 0.0));
    vec4 d1 = vec4(0.0);
#else
    vec4 mp = in_map ? MAP_PX(pix) : vec4(0.0);
    bool valid = mp.w > 0.5;
    vec3 G = mp.xyz;
    vec4 d0 = in_map ? DERIV(2 * pix) : vec4(0.0);
    vec4 d1 = in_map ? DERIV(2 * pix + 1) : vec4(0.0);
#endif
    ivec2 fl = FINE(tile);
    int first = entry.z;
    int n = clamp(entry.w & 0xffff, 0, CHUNK);  // this chunk's entries (w: n | last << 16)
    bool last = (entry.w >> 16) != 0;
    int li = int(gl_LocalInvocationIndex);
    int st = (HSR == 0 ? 1 : 3) * (entry.y * TILE * TILE + li);  // this pixel's state (entry.y >= 0: a tile of several chunks)
#if TILE * TILE >= CHUNK
    if (li < n) {  // one entry an invocation
        int q = FLIST(fl.x + first + li);
        int b = q * PRIM_NQ;
        s_id[li] = q;
        for (int j = 0; j < REC_ROWS; ++j) s_rec[li * REC_ROWS + j] = PRIM_ROW(b + j);
    }
#else
    // fewer invocations than entries (4x4 tiles: 16 against chunks of up to 32): each stages every
    // (TILE * TILE)-th entry
    for (int e = li; e < n; e += TILE * TILE) {
        int q = FLIST(fl.x + first + e);
        int b = q * PRIM_NQ;
        s_id[e] = q;
        for (int j = 0; j < REC_ROWS; ++j) s_rec[e * REC_ROWS + j] = PRIM_ROW(b + j);
    }
#endif
    memoryBarrierShared();
    barrier();
#if HSR == 0
    float msum = 0.0;
    uint best_key = 0xffffffffu;
    int best = -1;
    if (first > 0 && in_map) {
        uvec4 s0 = STATE0(st);
        msum = uintBitsToFloat(s0.x); best_key = s0.y; best = int(s0.z);
    }
#else
    float mb = 0.0, racc = 0.0, best_w = 0.0;
    vec3 cacc = vec3(0.0), nacc = vec3(0.0);
    vec2 best_b = vec2(0.0);
    int best = -1;
    if (first > 0 && in_map) {
        vec4 s0 = state[st], s1 = state[st + 1], s2 = state[st + 2];
        cacc = s0.xyz; mb = s0.w; nacc = s1.xyz; racc = s1.w;
        best_w = s2.x; best = floatBitsToInt(s2.y); best_b = s2.zw;
    }
#endif
    // the chunk: straight-line code (invalid pixels evaluate too, their result is dropped)
#if CHUNK == 16
    VS_STEP16(0)
#elif CHUNK == 8
    VS_STEP4(0) VS_STEP4(4)
#elif CHUNK == 4
    VS_STEP4(0)
#elif CHUNK == 1
    VS_STEP(0)
#elif CHUNK == 2
    VS_STEP(0) VS_STEP(1)
#elif CHUNK == 3
    VS_STEP(0) VS_STEP(1) VS_STEP(2)
#elif CHUNK == 32
    VS_STEP16(0) VS_STEP16(16)
#elif CHUNK == 12
    VS_STEP4(0) VS_STEP4(4) VS_STEP4(8)
#elif CHUNK == 24
    VS_STEP16(0) VS_STEP4(16) VS_STEP4(20)
#else
#error "CHUNK: 1, 2, 3, 4, 8, 12, 16, 24 or 32"
#endif
    if (!in_map) return;
    if (!last) {  // more passes follow for this tile: keep the state
#if HSR == 0
        state[st] = uvec4(floatBitsToUint(msum), best_key, uint(best), 0u);
#else
        state[st] = vec4(cacc, mb);
        state[st + 1] = vec4(nacc, racc);
        state[st + 2] = vec4(best_w, intBitsToFloat(best), best_b);
#endif
        return;
    }
    vec4 o0 = vec4(0.0), o1 = vec4(0.0, -1.0, 0.0, 0.0), o2 = vec4(0.0);
    if (valid) {
#if HSR == 0
        if (best >= 0) {
            float r = uintBitsToFloat(best_key & 0x7fffffffu);
            int b = best * PRIM_NQ;
            vec4 n1 = VS_PRIM(b + 1), n2 = VS_PRIM(b + 2), n3 = VS_PRIM(b + 3);  // the winner's edge weights, as vs_frag_tri
            vec3 ew = vec3(dot(G, n1.xyz) * n1.w, dot(G, n2.xyz) * n2.w, dot(G, n3.xyz) * n3.w);
            vec3 bary = vs_bary(ew, VS_KIND(best));
            vec3 c, nn;
            vs_fragment_attrs(best, G, r, bary, c, nn);
            float cov = min(1.0, msum);
            o0 = vec4(c * cov, cov);
            o1 = vec4(r, float(best), bary.xy);
            o2 = vec4(nn, 0.0);
        }
#else
        if (best >= 0) {
            o0 = vec4(cacc, mb);
            o1 = vec4(mb > 0.0 ? racc / mb : 0.0, float(best), best_b);
            o2 = vec4(nacc, 0.0);
        }
#endif
    }
    outbuf[2 * pix] = o0;
    outbuf[2 * pix + 1] = o1;
#if NEED_NORMAL
    outnrm[pix] = o2;
#endif
}
