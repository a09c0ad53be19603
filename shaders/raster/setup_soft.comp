#version 430
// Triangle setup on the GPU, pass 2 of 2 (numpy twin: toolkit/raster/primitives.py _soft_bits and
// pack_primitives): per drawn face, the edge bits of row 5 from the mesh's static edge adjacency and
// pass 1's per-face state (an edge shared with a drawn face seen side by side is tested hard; at a
// fold the farther face, later in front-to-back order, moves its ramp inwards), the float32 tie-break
// bits, and the attribute rows 8-15 (static, stored winding) with B and C swapped where pass 1 flipped
// the face.
layout(local_size_x = 64) in;
layout(std430, binding = 2) buffer Prims { vec4 prim[]; };
layout(std430, binding = 3) readonly buffer Code { int code[]; };       // (F, 3): 2 mate + same, or -2
layout(std430, binding = 5) readonly buffer State { int state[]; };
layout(std430, binding = 6) readonly buffer Keys { double key[]; };
layout(std430, binding = 7) readonly buffer Attr { vec4 attr[]; };      // (F, 8) rows 8-15, stored winding
layout(std430, binding = 8) readonly buffer Meta { int fmeta[]; };      // material | flags << 16 | face normal << 24
// TEXFETCH 1: the per-face reads through buffer textures of the same buffers (toolkit/gl/buffer_texture.py)
#ifndef TEXFETCH
#define TEXFETCH 0
#endif
#if TEXFETCH
layout(binding = 0) uniform isamplerBuffer t_code;
layout(binding = 1) uniform isamplerBuffer t_state;
layout(binding = 2) uniform usamplerBuffer t_key;    // one double a texel (rg32ui)
layout(binding = 3) uniform samplerBuffer t_attr;
layout(binding = 4) uniform isamplerBuffer t_meta;
layout(binding = 5) uniform samplerBuffer t_prim;
#define CODE(i) texelFetch(t_code, i).x
#define STATE(i) texelFetch(t_state, i).x
#define KEY(i) packDouble2x32(texelFetch(t_key, i).xy)
#define ATTR(i) texelFetch(t_attr, i)
#define FMETA(i) texelFetch(t_meta, i).x
#define PRIM(i) texelFetch(t_prim, i)
#else
#define CODE(i) code[i]
#define STATE(i) state[i]
#define KEY(i) key[i]
#define ATTR(i) attr[i]
#define FMETA(i) fmeta[i]
#define PRIM(i) prim[i]
#endif
uniform int n_faces;
// COMPACT 1: one invocation per face setup_tri.comp kept (its `kept` list), else one per face
#ifndef COMPACT
#define COMPACT 0
#endif
layout(std430, binding = 10) readonly buffer Kept { int n_kept; int kept[]; };
uniform int all_rows;  // 0: rows 11-15 are zero for every face here and nothing reads them (no normals, uvs)
#define PRIM_NQ 16

bool tie_break(vec3 n) { return n.x > 0.0 || (n.x == 0.0 && (n.y > 0.0 || (n.y == 0.0 && n.z > 0.0))); }

void main() {
#if COMPACT
    int i = int(gl_GlobalInvocationID.x);
    if (i >= n_kept) return;
    int f = kept[i];
#else
    int f = int(gl_GlobalInvocationID.x);
    if (f >= n_faces) return;
#endif
    int st = STATE(f);
    if ((st & 1) == 0) return;
    int fl = (st >> 1) & 1;
    double kf = KEY(f);
    int soft = 7;
    for (int k = 0; k < 3; ++k) {
        int m = CODE(3 * f + (fl != 0 ? 2 - k : k));  // slot k of a flipped face: stored edge 2 - k
        if (m < 0) continue;
        int mate = m >> 1;
        int sm = STATE(mate);
        if ((sm & 1) == 0) continue;  // the neighbour is not drawn: a silhouette, ramped
        if (((m ^ (sm >> 1) ^ fl) & 1) == 0) {
            soft -= 1 << k;  // side by side: internal, tested hard
        } else {
            double km = KEY(mate);  // a fold: the farther face (drawn later) moves its ramp inwards
            if (km < kf || (km == kf && mate < f)) soft += (1 << (k + 3)) - (1 << k);
        }
    }
    int o = f * PRIM_NQ;
    int bits = soft;
    if (tie_break(PRIM(o + 1).xyz)) bits += 1 << 6;
    if (tie_break(PRIM(o + 2).xyz)) bits += 1 << 7;
    if (tie_break(PRIM(o + 3).xyz)) bits += 1 << 8;
    int meta = FMETA(f);
    prim[o + 5] = vec4(float(bits), 0.0, 0.0, float((meta >> 16) & 0xff));
    int a = 8 * f;
    vec4 c0 = ATTR(a), c1 = ATTR(a + 1), c2 = ATTR(a + 2);
    vec4 m0 = ATTR(a + 3), m1 = ATTR(a + 4), m2 = ATTR(a + 5);
    if (fl != 0) {  // B and C swapped: colours, normals (a face normal is negated) and uvs
        vec3 t = c1.xyz; c1.xyz = c2.xyz; c2.xyz = t;
        t = m1.xyz; m1.xyz = m2.xyz; m2.xyz = t;
        if (((meta >> 24) & 1) != 0) { m0.xyz = -m0.xyz; m1.xyz = -m1.xyz; m2.xyz = -m2.xyz; }
        vec2 uvb = vec2(c2.w, m0.w), uvc = vec2(m1.w, m2.w);  // uv: (8.w, 9.w) A, (10.w, 11.w) B, (12.w, 13.w) C
        c2.w = uvc.x; m0.w = uvc.y; m1.w = uvb.x; m2.w = uvb.y;
    }
    prim[o + 8] = c0; prim[o + 9] = c1; prim[o + 10] = c2;
    if (all_rows != 0) {  // rows 11-15: normals, the uvs of B and C, tangents (zero for unlit meshes without uvs)
        prim[o + 11] = m0; prim[o + 12] = m1; prim[o + 13] = m2;
        prim[o + 14] = ATTR(a + 6); prim[o + 15] = ATTR(a + 7);
    }
}
