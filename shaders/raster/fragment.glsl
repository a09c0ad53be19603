// Fragment evaluation on the visual sphere [F (1)-(18)]; numpy twin: toolkit/raster/fragments.py.
// Primitive record: PRIM_NQ vec4 (layout: toolkit/raster/gl_raster.py pack_primitives). The tests read
// rows 0-7 (VsRec, loaded by vs_rec(p) through VS_REC(p, row): an includer may stage the rows, e.g.
// raster.comp in shared memory; default: the Prims buffer); row 5.x holds the edge bits: bit k set: triangle edge k ramped, clear: internal
// edge, tested hard; bit k + 3: the farther face of a fold, ramp moved one pixel inwards; row 6.xyz of a
// triangle the cosines between its edge normals (the corner model's; a line's or a particle's row 6
// holds a point). The attributes (rows 4-15, vs_fragment_attrs) are read from the Prims buffer by the
// primitive's global index.
#include "raster/steps.glsl"
#include "shading/texture.glsl"
#include "shading/lighting.glsl"
#ifndef MITER
#define MITER 1
#endif
#ifndef GUARD_PX
#define GUARD_PX 3.0
#endif
// Specialization (llvmpipe executes both sides of a divergent branch, so unused paths are compiled out):
// HAS_TRI / HAS_LINE / HAS_PARTICLE: primitive kinds present; NEED_TEX / NEED_NORMAL / NEED_BUMP: attributes.
#ifndef HAS_TRI
#define HAS_TRI 1
#endif
#ifndef HAS_LINE
#define HAS_LINE 1
#endif
#ifndef HAS_PARTICLE
#define HAS_PARTICLE 1
#endif
#ifndef NEED_TEX
#define NEED_TEX 1
#endif
#ifndef NEED_NORMAL
#define NEED_NORMAL 1
#endif
#ifndef NEED_BUMP
#define NEED_BUMP 1
#endif
#define PRIM_NQ 16
#define FLAG_NORMAL 1
#define FLAG_TEXTURE 2
#define FLAG_BUMP 4
layout(std430, binding = 2) readonly buffer Prims { vec4 prim[]; };
#ifndef VS_REC
#define VS_REC(p, row) prim[(p) * PRIM_NQ + (row)]
#endif
// the reads of a fragment's attributes by its primitive's global index (vs_fragment_attrs, VS_KIND):
// an includer may route them through a buffer texture of the same buffer (raster.comp, TEXFETCH)
#ifndef VS_PRIM
#define VS_PRIM(i) prim[i]
#endif

// Rows 0-7 of a record: all that the sphere tests read, loaded before any branch (llvmpipe turns a read
// under a divergent branch into a per-lane gather; straight-line code reading one index for the whole
// workgroup, as raster.comp's unrolled chunk does, gets a single load).
struct VsRec { vec4 q0, q1, q2, q3, q4, q5, q6, q7; };

VsRec vs_rec(int p) {
    VsRec R;
    R.q0 = VS_REC(p, 0); R.q1 = VS_REC(p, 1); R.q2 = VS_REC(p, 2); R.q3 = VS_REC(p, 3);
    R.q4 = VS_REC(p, 4); R.q5 = VS_REC(p, 5); R.q6 = VS_REC(p, 6); R.q7 = VS_REC(p, 7);
    return R;
}

// The cap test, scaled by 1/sin(cap radius): about the angular distance to the rim (for gpstep).
void vs_cap_test(VsRec R, vec3 G, vec3 dx, vec3 dy, out vec4 q0, out float gc, out float gcx, out float gcy) {
    q0 = R.q0;
    float inv_s = R.q7.w;  // 1 / sin of the cap radius, from float64
    gc = (dot(G, q0.xyz) - q0.w) * inv_s;
    gcx = dot(dx, q0.xyz) * inv_s;
    gcy = dot(dy, q0.xyz) * inv_s;
}

// the tie-break of edge k (vs_tie_break of its float32 normal), precomputed in bit k + 6 of row 5.x
bool vs_tie_bit(int bits, int k) {
    return ((bits >> (k + 6)) & 1) != 0;
}

#if STEP != 0
// edge k of a triangle under pstep / gpstep by its bits (numpy twin: fragments.evaluate): bit k + 3,
// the farther face of a fold: the ramp one pixel inwards (vs_inner_step); bit k: ramped (boundary,
// vs_edge_step); neither: hard (vs_hard_step). One ramp with a chosen offset, not three steps: every
// side of a divergent branch runs on a SIMD CPU.
float vs_tri_edge(int bits, int k, float g, float gx, float gy, float delta) {
    bool far = ((bits >> (k + 3)) & 1) != 0;
    bool ramped = far || ((bits >> k) & 1) != 0;
    float off = far ? -0.5 : 0.5;
#if STEP == 2
    float ramp = delta > 0.0 ? clamp(delta * g + off, 0.0, 1.0) : (g > 0.0 ? 1.0 : 0.0);  // delta 0: a constant map, no ramp
#else
    float s = vs_ramp_scale(gx, gy);
    float ramp = s > 0.0 ? clamp(g * s + off, 0.0, 1.0) : (g > 0.0 ? 1.0 : 0.0);
#endif
    return ramped ? ramp : vs_hard_step(g, vs_tie_bit(bits, k));
}
#endif

#if STEP != 0
// OVERLAP 1 (default, corner model "overlap"): a triangle's edge ramps combined by their overlaps
// (numpy twin: fragments.overlap_coverage); 0 (corner model "min"): their minimum, as (1b) prints it
#ifndef OVERLAP
#define OVERLAP 1
#endif
// the overlap of two edges' uncovered fractions u1, u2 of a pixel, by the cosine c = n1 . n2 of the
// angle between their inward normals: c = 1 nested (min), 0 independent (product), -1 disjoint
// (max(u1 + u2 - 1, 0)); in between, linear in |c| from the product
float vs_overlap(float u1, float u2, float c) {
    float p = u1 * u2;
    float t = c >= 0.0 ? min(u1, u2) : max(u1 + u2 - 1.0, 0.0);
    return p + abs(c) * (t - p);
}
// coverage = 1 - (u1 + u2 + u3) + the pairwise overlaps (the three regions outside a triangle's edges
// have no common point), kept within its bounds max(r1 + r2 + r3 - 2, 0) and min(r1, r2, r3); with at
// most one ramp partial it is that ramp (the minimum)
float vs_corners(float r1, float r2, float r3, float c12, float c23, float c31) {
    float mn = min(r1, min(r2, r3));
    if (mn <= 0.0 || r1 + r2 + r3 - mn >= 2.0) return mn;
    float u1 = 1.0 - r1, u2 = 1.0 - r2, u3 = 1.0 - r3;
    float cov = 1.0 - u1 - u2 - u3 + vs_overlap(u1, u2, c12) + vs_overlap(u2, u3, c23) + vs_overlap(u3, u1, c31);
    return clamp(cov, max(r1 + r2 + r3 - 2.0, 0.0), mn);
}
#endif

// barycentrics (b_A, b_B, b_C) from the edge weights a triangle test returns; zero for other kinds
vec3 vs_bary(vec3 ew, int kind) {
    if (kind != 0) return vec3(0.0);
    vec3 bb = max(vec3(ew.y, ew.z, ew.x), vec3(0.0));
    float sb = bb.x + bb.y + bb.z;
    return sb > 0.0 ? bb / sb : vec3(1.0 / 3.0);
}

// Each returns the mask in [0, 1]; inside: the pixel centre passes every test; r: distance;
// ew: the edge weights e (triangles; vs_bary makes the barycentrics of the fragment that needs them).
float vs_frag_tri(VsRec R, vec3 G, vec3 dx, vec3 dy, float delta, out bool inside, out float r, out vec3 ew) {
    vec4 q1 = R.q1, q2 = R.q2, q3 = R.q3, q4 = R.q4;
    int soft = int(R.q5.x);  // edge bits, fold bits, tie-break bits
    vec4 q0;
    float gc, gcx, gcy;
    vs_cap_test(R, G, dx, dy, q0, gc, gcx, gcy);
    inside = false;
    r = 0.0;
    ew = vec3(0.0);
#if MITER
    float m = vs_edge_step(gc, gcx, gcy, delta, true);
    if (m <= 0.0) return 0.0;
#else
    if (gc < -GUARD_PX * sqrt(gcx * gcx + gcy * gcy)) return 0.0;
    float m = 1.0;
#endif
    float g1 = dot(G, q1.xyz), g2 = dot(G, q2.xyz), g3 = dot(G, q3.xyz);
    inside = g1 >= 0.0 && g2 >= 0.0 && g3 >= 0.0;
#if STEP != 0
    // the cap only clips the ramps' corner spikes outside the triangle (numpy twin: fragments.evaluate)
    if (inside) m = 1.0;
    // internal edges (bit clear) are hard and watertight, boundary edges ramped
    float r1 = vs_tri_edge(soft, 0, g1, dot(dx, q1.xyz), dot(dy, q1.xyz), delta);
    float r2 = vs_tri_edge(soft, 1, g2, dot(dx, q2.xyz), dot(dy, q2.xyz), delta);
    float r3 = vs_tri_edge(soft, 2, g3, dot(dx, q3.xyz), dot(dy, q3.xyz), delta);
    float mr = min(r1, min(r2, r3));  // [F (1b)]
#if OVERLAP
    // with one ramped edge or none (a mesh's interior; most triangles along a closed mesh's silhouette)
    // the other steps are 0 or 1 and the overlaps give the minimum; with two or three (a soup, a
    // silhouette's corner) the corner model, by the cosines between the edge normals (record row 6.xyz).
    // The branch is on the primitive, the same for every pixel of a workgroup: skipped whole
    int rb = (soft | (soft >> 3)) & 7;
    if ((rb & (rb - 1)) != 0) mr = vs_corners(r1, r2, r3, R.q6.x, R.q6.y, R.q6.z);
#endif
    m = min(m, mr);
#else
    m = min(m, vs_hard_step(g1, vs_tie_bit(soft, 0)));
    m = min(m, vs_hard_step(g2, vs_tie_bit(soft, 1)));
    m = min(m, vs_hard_step(g3, vs_tie_bit(soft, 2)));
#endif
    if (m <= 0.0) {
        inside = false;
        return 0.0;
    }
    vec3 e = vec3(g1 * q1.w, g2 * q2.w, g3 * q3.w);
    float se = e.x + e.y + e.z;
    r = se > 0.0 ? q4.x / se : q4.z;
    r = clamp(r, q4.y, q4.z);
    ew = e;
    return m;
}

float vs_frag_line(VsRec R, vec3 G, vec3 dx, vec3 dy, float delta, out bool inside, out float r, out vec3 ew) {
    vec4 q0;
    float gc, gcx, gcy;
    vs_cap_test(R, G, dx, dy, q0, gc, gcx, gcy);
    inside = false;
    r = 0.0;
    ew = vec3(0.0);
    vec4 q1 = R.q1, q4 = R.q4, q5 = R.q5;
    float g = dot(G, q1.xyz);
    float gx = dot(dx, q1.xyz), gy = dot(dy, q1.xyz);
    float half_w = 0.5 * q5.y;
#if STEP == 2
    float w = delta > 0.0 ? 1.0 / delta : 0.0;
#else
    float w = vs_ramp_width(gx, gy);
#endif
    float d = w > 0.0 ? abs(g) / w : 1e30;
#if STEP == 0
    float prof = d < half_w ? 1.0 : 0.0;
#else
    float prof = clamp(half_w + 0.5 - d, 0.0, 1.0);
#endif
    float seg = vs_edge_step(gc, gcx, gcy, delta, true);
    float m = min(prof, seg);
    if (m <= 0.0) return 0.0;
    inside = d <= half_w && gc >= 0.0;
    vec3 A = R.q6.xyz, B = R.q7.xyz;
    vec3 Gp = G - g * q1.xyz;
    float den = dot(cross(Gp, B - A), q1.xyz);
    r = den > 0.0 ? q1.w / den : q4.z;
    r = clamp(r, q4.y, q4.z);
    return m;
}

float vs_frag_particle(VsRec R, vec3 G, vec3 dx, vec3 dy, float delta, out bool inside, out float r, out vec3 ew) {
    vec4 q0;
    float gc, gcx, gcy;
    vs_cap_test(R, G, dx, dy, q0, gc, gcx, gcy);
    inside = false;
    r = 0.0;
    ew = vec3(0.0);
    bool eye_in = q0.w <= -1.0;
    float m = eye_in ? 1.0 : vs_edge_step(gc, gcx, gcy, delta, true);
    if (m <= 0.0) return 0.0;
    inside = eye_in || gc >= 0.0;
    vec4 q4 = R.q4;
    vec3 P = R.q6.xyz;
    float rad = R.q5.z;
    float gp = dot(G, P);
    float disc = max(gp * gp - dot(P, P) + rad * rad, 0.0);
    r = eye_in ? gp + sqrt(disc) : gp - sqrt(disc);
    r = clamp(r, q4.y, q4.z);
    return m;
}

// any kind (compiled-out kinds are absent from the scene)
float vs_fragment(VsRec R, vec3 G, vec3 dx, vec3 dy, float delta, out bool inside, out float r, out vec3 ew) {
    int kind = int(R.q4.w);
    inside = false;
    r = 0.0;
    ew = vec3(0.0);
#if HAS_TRI
    if (kind == 0) return vs_frag_tri(R, G, dx, dy, delta, inside, r, ew);
#endif
#if HAS_LINE
    if (kind == 1) return vs_frag_line(R, G, dx, dy, delta, inside, r, ew);
#endif
#if HAS_PARTICLE
    if (kind == 2) return vs_frag_particle(R, G, dx, dy, delta, inside, r, ew);
#endif
    return 0.0;
}

// the kind of primitive p (a constant where the frame has triangles only: no per-pixel gather)
#if HAS_LINE || HAS_PARTICLE
#define VS_KIND(p) int(VS_PRIM((p) * PRIM_NQ + 4).w)
#else
#define VS_KIND(p) 0
#endif

// colour (base, before per-pixel lighting) and normal of a fragment; only what the flags ask for
void vs_fragment_attrs(int p, vec3 G, float r, vec3 bary, out vec3 color, out vec3 normal) {
    int b = p * PRIM_NQ;
    int kind = VS_KIND(p);
    vec4 q5 = VS_PRIM(b + 5);
    int flags = int(q5.w);
    int mi = int(VS_PRIM(b + 6).w);
    vec4 c0 = VS_PRIM(b + 8), c1 = VS_PRIM(b + 9), c2 = VS_PRIM(b + 10);
    normal = vec3(0.0);
    if (kind == 0) {
        color = bary.x * c0.xyz + bary.y * c1.xyz + bary.z * c2.xyz;
#if NEED_TEX || NEED_NORMAL
        if ((flags & (FLAG_TEXTURE | FLAG_NORMAL)) == 0) return;
        vec4 n0 = VS_PRIM(b + 11), n1 = VS_PRIM(b + 12), n2 = VS_PRIM(b + 13);
        vec2 uv = bary.x * vec2(c0.w, c1.w) + bary.y * vec2(c2.w, n0.w) + bary.z * vec2(n1.w, n2.w);
#endif
#if NEED_TEX
        if ((flags & FLAG_TEXTURE) != 0) {
            ivec4 t = floatBitsToInt(MAT_ROW(mi * MAT_NQ + 3));
            color *= vs_sample_bilinear(t.x, t.y, t.z, t.w, uv, true);
        }
#endif
#if NEED_NORMAL
        if ((flags & FLAG_NORMAL) != 0) {
            vec3 nrm = bary.x * n0.xyz + bary.y * n1.xyz + bary.z * n2.xyz;
#if NEED_BUMP
            if ((flags & FLAG_BUMP) != 0) {
                ivec4 bt = floatBitsToInt(MAT_ROW(mi * MAT_NQ + 4));
                float scale = MAT_ROW(mi * MAT_NQ + 2).w;
                vec2 f = vs_texture_gradient(bt.x, bt.y, bt.z, uv) * scale;
                vec3 pu = VS_PRIM(b + 14).xyz, pv = VS_PRIM(b + 15).xyz;
                vec3 pn = cross(pu, pv);
                float sgn = dot(pn, nrm) < 0.0 ? -1.0 : 1.0;
                vec3 Nn = sgn * nrm * length(pn) / max(length(nrm), 1e-30);
                float ln = length(Nn);
                ln = ln > 0.0 ? ln : 1.0;
                nrm = sgn * (Nn + (f.x * cross(Nn, pv) + f.y * cross(pu, Nn)) / ln);
            }
#endif
            float l = length(nrm);
            normal = l > 0.0 ? nrm / l : nrm;
        }
#endif
        return;
    }
    color = c0.xyz;
#if HAS_PARTICLE && (NEED_TEX || NEED_NORMAL)
    if (kind == 2) {
        vec3 P = VS_PRIM(b + 6).xyz;
        float rad = q5.z;
        if ((flags & FLAG_TEXTURE) != 0) {
            float lp = length(P);
            vec2 uv = vec2(dot(G, VS_PRIM(b + 1).xyz), dot(G, VS_PRIM(b + 2).xyz)) * (lp / (2.0 * rad)) + 0.5;
            ivec4 t = floatBitsToInt(MAT_ROW(mi * MAT_NQ + 3));
            color *= vs_sample_bilinear(t.x, t.y, t.z, t.w, clamp(uv, 0.0, 1.0), false);
        }
        if ((flags & FLAG_NORMAL) != 0) {
            vec3 nrm = (r * G - P) / rad;
            float l = length(nrm);
            normal = l > 0.0 ? nrm / l : nrm;
        }
    }
#endif
}
