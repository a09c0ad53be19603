#version 430
// Triangle setup on the GPU, pass 1 of 2 (numpy twin: toolkit/raster/primitives.py _setup_mesh and
// _triangle_rows, the same formulas in the same operation order, in float64). One invocation per
// face of the meshes set up here: winding and culling, the sort key, then the geometric rows 0-4, 6
// and 7 of the primitive record (layout: toolkit/raster/gl_raster.py pack_primitives) and the binning
// record (cap axis, cap angle b). The vertices arrive eye-relative in float64 (the eye subtracted on
// the CPU), so nothing is lost far from the origin.
//
// Every product that must be exactly negated between two faces sharing an edge (A x B and B x A) is
// `precise`: no fused multiply-add contracts one of them differently.
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Rel { double rel[]; };       // (V, 3) eye-relative vertices
layout(std430, binding = 1) readonly buffer Faces { int faces[]; };      // (F, 3) vertex indices
layout(std430, binding = 2) writeonly buffer Prims { vec4 prim[]; };     // (F, 16) records
layout(std430, binding = 4) writeonly buffer PBin { vec4 pbin[]; };      // (F,) (cap axis, cos), b set by the CPU
layout(std430, binding = 9) writeonly buffer CapSin { float capsin[]; }; // (F,) sin of the cap radius
layout(std430, binding = 5) writeonly buffer State { int state[]; };     // bit 0 drawn, bit 1 flipped
layout(std430, binding = 6) writeonly buffer Keys { double key[]; };     // |centroid|
layout(std430, binding = 8) readonly buffer Meta { int fmeta[]; };       // material | flags << 16 | cull << 25
// COMPACT 1 (back faces culled): two dispatches. PASS 0, one invocation per face, does the winding
// test only: a culled face gets its state and empty binning record, a kept one is appended to `kept`
// (any order: every record is written at its face's index). PASS 1, one invocation per kept face, does
// the whole setup. llvmpipe runs every instruction for every lane of a SIMD group, returned or not:
// one pass over all faces did the float64 setup of the culled half too. COMPACT 0: one pass.
#ifndef COMPACT
#define COMPACT 0
#endif
#ifndef PASS
#define PASS 1
#endif
layout(std430, binding = 10) buffer Kept { int n_kept; int kept[]; };
uniform int n_faces;
uniform int cull_back;
// TEXFETCH 1: the vertex and face reads through buffer textures of the same buffers
// (toolkit/gl/buffer_texture.py: llvmpipe loads an SSBO element at a per-invocation index lane by lane)
#ifndef TEXFETCH
#define TEXFETCH 0
#endif
#if TEXFETCH
layout(binding = 0) uniform usamplerBuffer t_rel;   // one double a texel (rg32ui)
layout(binding = 1) uniform isamplerBuffer t_faces;
#define REL(i) packDouble2x32(texelFetch(t_rel, i).xy)
#define FACES(i) texelFetch(t_faces, i).x
#else
#define REL(i) rel[i]
#define FACES(i) faces[i]
#endif
#define PRIM_NQ 16
#define DET_EPS 1e-12lf

dvec3 vtx(int i) { return dvec3(REL(3 * i), REL(3 * i + 1), REL(3 * i + 2)); }

// a . b summed as numpy's einsum sums a last axis of 3: (x + z) + y
double dot3(dvec3 a, dvec3 b) {
    precise double r = a.x * b.x + a.z * b.z;
    precise double s = r + a.y * b.y;
    return s;
}

dvec3 cross3(dvec3 a, dvec3 b) {
    precise dvec3 c = dvec3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
    return c;
}

double len3(dvec3 a) { return sqrt(dot3(a, a)); }

// (a / |a|, |a|), a zero vector stays zero
dvec3 unit3(dvec3 a, out double n) {
    n = len3(a);
    double s = n > 0.0lf ? n : 1.0lf;
    return a / s;
}

double sq3(dvec3 p, dvec3 q) {  // |p - q|^2 summed in order
    precise dvec3 d = p - q;
    precise double r = (d.x * d.x + d.y * d.y) + d.z * d.z;
    return r;
}

double segment_distance2(dvec3 P, dvec3 d) {
    double dd = dot3(d, d);
    double s = -dot3(P, d) / (dd > 0.0lf ? dd : 1.0lf);
    s = clamp(s, 0.0lf, 1.0lf);
    precise dvec3 X = P + s * d;
    return dot3(X, X);
}

// distance from the eye (the origin) to the nearest point of the triangle (primitives._eye_distance)
double eye_distance(dvec3 A, dvec3 B, dvec3 C, double plane_distance) {
    dvec3 AB = B - A, AC = C - A;
    dvec3 N = cross3(AB, AC);
    double nn = dot3(N, N);
    double nn_safe = nn > 0.0lf ? nn : 1.0lf;
    double t = dot3(A, N) / nn_safe;
    precise dvec3 F = t * N - A;
    double u = dot3(cross3(F, AC), N) / nn_safe;
    double v = dot3(cross3(AB, F), N) / nn_safe;
    bool inside = u >= 0.0lf && v >= 0.0lf && nn > 0.0lf && u + v <= 1.0lf;
    double e = segment_distance2(A, AB);
    e = min(e, segment_distance2(B, C - B));
    e = min(e, segment_distance2(C, A - C));
    return inside ? abs(plane_distance) : sqrt(e);
}

void main() {
#if COMPACT && PASS == 1
    int i = int(gl_GlobalInvocationID.x);
    if (i >= n_kept) return;
    int f = kept[i];
#else
    int f = int(gl_GlobalInvocationID.x);
    if (f >= n_faces) return;
#endif
    int ia = FACES(3 * f), ib = FACES(3 * f + 1), ic = FACES(3 * f + 2);
    dvec3 A = vtx(ia), B = vtx(ib), C = vtx(ic);
    double la, lb, lc;
    dvec3 ah = unit3(A, la), bh = unit3(B, lb), ch = unit3(C, lc);
    // winding and culling
    double det_hat = dot3(ah, cross3(bh, ch));
    bool fl = det_hat < 0.0lf;
    bool keep = abs(det_hat) > DET_EPS && la > 0.0lf && lb > 0.0lf && lc > 0.0lf;
    // front faces have det < 0 in the stored winding; bit 25 of a face's meta: cull its back side
    // (cull_back "auto", toolkit/raster/topology.py auto_cull), the uniform: every face's
    if (cull_back != 0 || ((fmeta[f] >> 25) & 1) != 0) keep = keep && fl;
    if (!keep) {  // culled: nothing else is read for it (its key, records and cap stay unset)
        state[f] = int(fl) << 1;
        pbin[f] = vec4(0.0, 0.0, 0.0, 1.0);
        capsin[f] = 0.0;
        return;
    }
#if COMPACT && PASS == 0
    kept[atomicAdd(n_kept, 1)] = f;
    return;
#endif
    if (fl) {  // drawn with det > 0: B and C swapped
        dvec3 t = B; B = C; C = t;
        t = bh; bh = ch; ch = t;
        double s = lb; lb = lc; lc = s;
    }
    precise dvec3 csum = (A + B) + C;
    key[f] = len3(csum / 3.0lf);
    // miter / bounding cap [F (4)-(5)]
    double a = sq3(bh, ch), b = sq3(ch, ah), c = sq3(ah, bh);
    double os = (b + c - a) * a, ot = (c + a - b) * b, op = (a + b - c) * c;
    double tot = os + ot + op;
    bool ok = tot > 1e-300lf;
    double safe = ok ? tot : 1.0lf;
    precise dvec3 S = (os * ah + ot * bh + op * ch) / safe;
    if (os <= 0.0lf) S = 0.5lf * (bh + ch);
    if (ot <= 0.0lf) S = 0.5lf * (ch + ah);
    if (op <= 0.0lf) S = 0.5lf * (ah + bh);
    double s_len;
    dvec3 s_hat = unit3(S, s_len);
    ok = ok && s_len > 0.0lf;
    int meta = fmeta[f];
    state[f] = int(ok) | (int(fl) << 1);
    if (!ok) {  // the miter cap is degenerate (collinear corners): culled
        pbin[f] = vec4(0.0, 0.0, 0.0, 1.0);
        capsin[f] = 0.0;
        return;
    }
    // edge normals, winding determinant, distance bounds
    dvec3 e0 = cross3(A, B), e1 = cross3(B, C), e2 = cross3(C, A);
    double l0, l1, l2;
    dvec3 n0 = unit3(e0, l0), n1 = unit3(e1, l1), n2 = unit3(e2, l2);
    double det = dot3(A, e1);
    precise dvec3 Np = (e0 + e1) + e2;
    double lnp = len3(Np);
    double rmax = max(max(la, lb), lc);
    double rmin = min(eye_distance(A, B, C, det / (lnp > 0.0lf ? lnp : 1.0lf)), rmax);
    int o = f * PRIM_NQ;
    prim[o] = vec4(s_hat, float(s_len));
    prim[o + 1] = vec4(n0, float(l0));
    prim[o + 2] = vec4(n1, float(l1));
    prim[o + 3] = vec4(n2, float(l2));
    prim[o + 4] = vec4(float(det), float(rmin), float(rmax), 0.0);  // kind 0: triangle
    // row 6.xyz of a triangle: the cosines between its edge normals (the corner model's; a line's or a
    // particle's row 6 holds a point)
    prim[o + 6] = vec4(float(dot3(n0, n1)), float(dot3(n1, n2)), float(dot3(n2, n0)), float(meta & 0xffff));
    double sn = sqrt(max(1.0lf - s_len * s_len, 0.0lf));
    prim[o + 7] = vec4(B, float(1.0lf / max(sn, 1e-12lf)));
    // the cap angle b for binning is computed on the CPU, atan2(sin, cos) in float64 from these two
    // float32 numbers (each with a relative error of float32: b too, also for the small caps whose
    // cosine is all but 1): GLSL has no float64 trigonometry, and llvmpipe's float32 asin and acos
    // err by up to 1e-4 rad
    pbin[f] = vec4(s_hat, float(s_len));
    capsin[f] = float(sn);
}
