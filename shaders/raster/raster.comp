#version 430
// One workgroup per TILE x TILE tile of the map: walks its coarse tile's list in order, keeps the
// primitives whose cap meets the tile's cone (ordered compaction), and evaluates them per pixel.
// HSR: 0 depth test, 1 front-to-back coverage accumulation [F (19)-(20)], 2 sum.
#include "raster/fragment.glsl"
#include "raster/binning.glsl"
#ifndef TILE
#define TILE 16
#endif
#ifndef CT
#define CT 8
#endif
#ifndef HSR
#define HSR 0
#endif
#ifndef NT
#define NT 256  // TILE * TILE, given as a literal (GLSL 4.30 wants one in local_size_x)
#endif
layout(local_size_x = NT) in;
layout(std430, binding = 0) readonly buffer MapBuf { vec4 map_px[]; };
layout(std430, binding = 1) readonly buffer Deriv { vec4 deriv[]; };
layout(std430, binding = 3) readonly buffer Tiles { vec4 tiles[]; };
layout(std430, binding = 5) readonly buffer Lists { int lists[]; };
layout(std430, binding = 6) readonly buffer Counts { int counts[]; };
layout(std430, binding = 7) writeonly buffer Out { vec4 outbuf[]; };      // (rgb premultiplied, coverage), (r, id, bA, bB)
layout(std430, binding = 8) writeonly buffer OutN { vec4 outnrm[]; };     // (normal, 0)
uniform ivec2 size;
uniform int tiles_x;
uniform int coarse_x;
uniform int capacity;
shared uint s_scan[NT];
shared int s_idx[NT];
shared int s_done;

void main() {
    uint lid = gl_LocalInvocationIndex;
    ivec2 tcoord = ivec2(gl_WorkGroupID.xy);
    int tile = tcoord.y * tiles_x + tcoord.x;
    ivec2 pxy = tcoord * TILE + ivec2(int(lid) % TILE, int(lid) / TILE);
    bool px_on = pxy.x < size.x && pxy.y < size.y;
    int pix = pxy.y * size.x + pxy.x;
    vec4 mp = px_on ? map_px[pix] : vec4(0.0);
    px_on = px_on && mp.w > 0.5;
    vec3 G = mp.xyz;
    vec4 d0 = px_on ? deriv[2 * pix] : vec4(0.0);
    vec4 d1 = px_on ? deriv[2 * pix + 1] : vec4(0.0);
    vec4 t0 = tiles[2 * tile], t1 = tiles[2 * tile + 1];
    int ct = (tcoord.y / CT) * coarse_x + tcoord.x / CT;
    int count = t0.w < 0.0 ? 0 : counts[ct];
    if (lid == 0u) s_done = 0;
    barrier();
    bool done = !px_on;
    if (done) atomicAdd(s_done, 1);
    float msum = 0.0;
#if HSR == 0
    float best_in_r = 3.0e38, best_any_r = 3.0e38;
    int best_in = -1, best_any = -1;
#else
    float mb = 0.0, racc = 0.0, best_w = 0.0;
    vec3 cacc = vec3(0.0), nacc = vec3(0.0);
    int best = -1;
#endif
    for (int base = 0; base < count; base += NT) {
        barrier();
        if (s_done >= NT) break;
        int k = base + int(lid);
        int p = -1;
        uint flag = 0u;
        if (k < count) {
            p = lists[ct * capacity + k];
            if (vs_cone_cap_overlap(t0, t1, prim[p * PRIM_NQ], prim[p * PRIM_NQ + 5])) flag = 1u;
        }
        s_scan[lid] = flag;
        barrier();
        for (uint off = 1u; off < uint(NT); off <<= 1) {
            uint v = s_scan[lid];
            if (lid >= off) v += s_scan[lid - off];
            barrier();
            s_scan[lid] = v;
            barrier();
        }
        uint total = s_scan[NT - 1];
        if (flag == 1u) s_idx[s_scan[lid] - 1u] = p;
        barrier();
        if (!done) {
            for (uint j = 0u; j < total; ++j) {
                int q = s_idx[j];
                bool ins;
                float r;
                vec3 bary;
                float m = vs_fragment(q, G, d0.xyz, d1.xyz, d0.w, ins, r, bary);
                if (m <= 0.0) continue;
#if HSR == 0
                msum += m;
                if (ins && r < best_in_r) { best_in_r = r; best_in = q; }
                if (r < best_any_r) { best_any_r = r; best_any = q; }
#else
#if HSR == 1
                float w = min(m, 1.0 - mb);
#else
                float w = m;
#endif
                if (w <= 0.0) continue;
                vec3 c, n;
                vs_fragment_attrs(q, G, r, bary, c, n);
                mb += w;
                cacc += w * c;
                nacc += w * n;
                racc += w * r;
                if (w > best_w) { best_w = w; best = q; }
#if HSR == 1
                if (mb >= 1.0) { done = true; atomicAdd(s_done, 1); break; }
#endif
#endif
            }
        }
    }
    if (!(pxy.x < size.x && pxy.y < size.y)) return;
    vec4 o0 = vec4(0.0), o1 = vec4(0.0, -1.0, 0.0, 0.0), o2 = vec4(0.0);
    if (px_on) {
#if HSR == 0
        int win = best_in >= 0 ? best_in : best_any;
        if (win >= 0) {
            bool ins;
            float r;
            vec3 bary, c, n;
            vs_fragment(win, G, d0.xyz, d1.xyz, d0.w, ins, r, bary);
            vs_fragment_attrs(win, G, r, bary, c, n);
            float cov = min(1.0, msum);
            o0 = vec4(c * cov, cov);
            o1 = vec4(r, float(win), bary.x, bary.y);
            o2 = vec4(n, 0.0);
        }
#else
        if (best >= 0) {
            bool ins;
            float r;
            vec3 bary;
            vs_fragment(best, G, d0.xyz, d1.xyz, d0.w, ins, r, bary);
            o0 = vec4(cacc, mb);
            o1 = vec4(mb > 0.0 ? racc / mb : 0.0, float(best), bary.x, bary.y);
            o2 = vec4(nacc, 0.0);
        }
#endif
    }
    outbuf[2 * pix] = o0;
    outbuf[2 * pix + 1] = o1;
    outnrm[pix] = o2;
}
