#version 430
// Perspective map: one unit direction per pixel, rows [u_row0, u_row0 + u_rows) of a (W, H) picture.
// Each invocation computes VSTK_MAP_QUAD = 4 neighbouring pixels of one row, so that their validity
// bytes fill one uint. Output, row-major within the chunk:
//   SSBO 0: float x, y, z per pixel (the (rows, W, 3) float32 array, no padding);
//   SSBO 1: one byte per pixel, 1 = valid, rows padded to a multiple of 4 bytes (the bool array).
// Both are downloaded straight into the numpy results: no post-processing on the CPU.
//
// Specialized (gl.py defines VSTK_MODEL and VSTK_PARAMS): the model id and its 16 parameters are
// compile-time constants, so the compiler drops the other models and every branch the parameters
// decide. llvmpipe executes all branches of an if/switch under a mask, so the generic dispatch on a
// uniform model id costs every model's arithmetic on every pixel. Without the defines the model and
// parameters come from the uniforms u_model and u_p (one program for every map).
#include "projection/models.glsl"

#ifndef VSTK_LOCAL_X
#define VSTK_LOCAL_X 16
#endif
#ifndef VSTK_LOCAL_Y
#define VSTK_LOCAL_Y 8
#endif
layout(local_size_x = VSTK_LOCAL_X, local_size_y = VSTK_LOCAL_Y) in;
layout(std430, binding = 0) buffer Dirs { float dirs[]; };
layout(std430, binding = 1) buffer Valid { uint valid[]; };

uniform ivec2 u_size;
uniform int u_row0;
uniform int u_rows;
#ifndef VSTK_MODEL
uniform int u_model;
uniform vec4 u_p[4];
#endif

void main() {
    ivec2 g = ivec2(gl_GlobalInvocationID.xy);
    int quads = (u_size.x + 3) / 4;
    if (g.x >= quads || g.y >= u_rows) return;
#ifdef VSTK_MODEL
    const int model = VSTK_MODEL;
    const vec4 p[4] = VSTK_PARAMS;
#else
    int model = u_model;
    vec4 p[4] = u_p;
#endif
    double t = (double(u_row0 + g.y) + 0.5lf) / double(u_size.y);
    uint bits = 0u;
    for (int j = 0; j < 4; ++j) {
        int x = 4 * g.x + j;
        if (x >= u_size.x) break;
        dvec2 st = dvec2((double(x) + 0.5lf) / double(u_size.x), t);
        vec4 r = vstk_unproject(model, st, p);
        bool ok = r.w > 0.5 && !any(isnan(r.xyz)) && !any(isinf(r.xyz));
        vec3 d = ok ? r.xyz : vec3(0.0);
        int i = 3 * (g.y * u_size.x + x);
        dirs[i] = d.x;
        dirs[i + 1] = d.y;
        dirs[i + 2] = d.z;
        bits |= (ok ? 1u : 0u) << (8 * j);
    }
    valid[g.y * quads + g.x] = bits;
}
