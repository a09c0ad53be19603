#version 430
// One invocation per pixel, one workgroup per TILE x TILE tile: walks the tile's ordered primitive list
// (from bin_refine.comp) and evaluates the sphere tests, so the cost follows the covered pixels.
// HSR: 0 depth test, 1 front-to-back coverage accumulation [F (19)-(20)], 2 sum. No barriers.
#include "raster/fragment.glsl"
#ifndef TILE
#define TILE 16
#endif
#ifndef HSR
#define HSR 0
#endif
layout(local_size_x = TILE, local_size_y = TILE) in;
layout(std430, binding = 0) readonly buffer MapBuf { vec4 map_px[]; };
layout(std430, binding = 1) readonly buffer Deriv { vec4 deriv[]; };
layout(std430, binding = 12) readonly buffer FineLists { int flist[]; };
layout(std430, binding = 13) readonly buffer FineOff { ivec2 fine[]; };
layout(std430, binding = 7) writeonly buffer Out { vec4 outbuf[]; };      // (rgb premultiplied, coverage), (r, id, bA, bB)
layout(std430, binding = 8) writeonly buffer OutN { vec4 outnrm[]; };     // (normal, 0)
uniform ivec2 size;
uniform int tiles_x;
uniform int first_line;      // primitive index ranges by kind (depth and sum modes sort by kind)
uniform int first_particle;

// first position in flist[a, b) (ascending) holding a value >= v
int vs_lower_bound(int a, int b, int v) {
    while (a < b) {
        int mid = (a + b) / 2;
        if (flist[mid] < v) a = mid + 1; else b = mid;
    }
    return a;
}

#if HSR == 0
#define VS_UPDATE \
    if (m > 0.0) { \
        msum += m; \
        if (ins && r < best_in_r) { best_in_r = r; best_in = q; best_in_b = bary; } \
        if (r < best_any_r) { best_any_r = r; best_any = q; best_any_b = bary; } \
    }
#elif HSR == 2
#define VS_UPDATE \
    if (m > 0.0) { \
        vec3 c, n; \
        vs_fragment_attrs(q, G, r, bary, c, n); \
        mb += m; cacc += m * c; nacc += m * n; racc += m * r; \
        if (m > best_w) { best_w = m; best = q; best_b = bary; } \
    }
#endif

void main() {
    ivec2 tcoord = ivec2(gl_WorkGroupID.xy);
    int tile = tcoord.y * tiles_x + tcoord.x;
    ivec2 pxy = ivec2(gl_GlobalInvocationID.xy);
    if (pxy.x >= size.x || pxy.y >= size.y) return;
    int pix = pxy.y * size.x + pxy.x;
    vec4 mp = map_px[pix];
    vec4 o0 = vec4(0.0), o1 = vec4(0.0, -1.0, 0.0, 0.0), o2 = vec4(0.0);
    if (mp.w > 0.5) {
        vec3 G = mp.xyz;
        vec4 d0 = deriv[2 * pix];
        vec4 d1 = deriv[2 * pix + 1];
        ivec2 fl = fine[tile];
        float msum = 0.0;
#if HSR == 0
        float best_in_r = 3.0e38, best_any_r = 3.0e38;
        int best_in = -1, best_any = -1;
        vec3 best_in_b = vec3(0.0), best_any_b = vec3(0.0);
#else
        float mb = 0.0, racc = 0.0, best_w = 0.0;
        vec3 cacc = vec3(0.0), nacc = vec3(0.0), best_b = vec3(0.0);
        int best = -1;
#endif
#if HSR == 1
        // front to back: one loop in the global (distance) order
        for (int k = fl.x; k < fl.x + fl.y; ++k) {
            int q = flist[k];
            bool ins;
            float r;
            vec3 bary;
            float m = vs_fragment(q, G, d0.xyz, d1.xyz, d0.w, ins, r, bary);
            if (m <= 0.0) continue;
            float w = min(m, 1.0 - mb);
            if (w <= 0.0) continue;
            vec3 c, n;
            vs_fragment_attrs(q, G, r, bary, c, n);
            mb += w;
            cacc += w * c;
            nacc += w * n;
            racc += w * r;
            if (w > best_w) { best_w = w; best = q; best_b = bary; }
            if (mb >= 1.0) break;
        }
#else
        // depth / sum: the primitives are sorted by kind, so each kind gets its own loop (a GPU
        // without divergent branches pays for every kind's code in a mixed loop)
        int k_line = vs_lower_bound(fl.x, fl.x + fl.y, first_line);
        int k_part = vs_lower_bound(k_line, fl.x + fl.y, first_particle);
#if HAS_TRI
        for (int k = fl.x; k < k_line; ++k) {
            int q = flist[k];
            bool ins;
            float r;
            vec3 bary;
            float m = vs_frag_tri(q, G, d0.xyz, d1.xyz, d0.w, ins, r, bary);
            VS_UPDATE
        }
#endif
#if HAS_LINE
        for (int k = k_line; k < k_part; ++k) {
            int q = flist[k];
            bool ins;
            float r;
            vec3 bary;
            float m = vs_frag_line(q, G, d0.xyz, d1.xyz, d0.w, ins, r, bary);
            VS_UPDATE
        }
#endif
#if HAS_PARTICLE
        for (int k = k_part; k < fl.x + fl.y; ++k) {
            int q = flist[k];
            bool ins;
            float r;
            vec3 bary;
            float m = vs_frag_particle(q, G, d0.xyz, d1.xyz, d0.w, ins, r, bary);
            VS_UPDATE
        }
#endif
#endif
#if HSR == 0
        bool have_in = best_in >= 0;
        int win = have_in ? best_in : best_any;
        if (win >= 0) {
            float r = have_in ? best_in_r : best_any_r;
            vec3 bary = have_in ? best_in_b : best_any_b;
            vec3 c, n;
            vs_fragment_attrs(win, G, r, bary, c, n);
            float cov = min(1.0, msum);
            o0 = vec4(c * cov, cov);
            o1 = vec4(r, float(win), bary.x, bary.y);
            o2 = vec4(n, 0.0);
        }
#else
        if (best >= 0) {
            o0 = vec4(cacc, mb);
            o1 = vec4(mb > 0.0 ? racc / mb : 0.0, float(best), best_b.x, best_b.y);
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
