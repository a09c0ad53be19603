#version 430
// Box filter of a frame rendered into an N x N supersampled map (Rasterizer(supersample=N)), on the
// GPU: every N x N block of sub-samples becomes one output pixel, as toolkit.raster.result.box_resolve
// does it in numpy (the reference of the tests). Colour and coverage: the means over the block's
// valid sub-samples; depth: the mean over its covered sub-samples (0 where none is); prim id and
// barycentrics: those of the first sub-sample with the largest coverage. Only the resolved frame is
// read back (1/N^2 of the sub-sample frame).
#ifndef N
#define N 2
#endif
layout(local_size_x = 16, local_size_y = 16) in;
layout(std430, binding = 0) readonly buffer Map { vec4 map_dirs[]; };   // (N H, N W): dir, validity
layout(std430, binding = 1) readonly buffer Sub { vec4 sub[]; };        // (N H, N W, 2): (rgb, cov), (r, id, bA, bB)
layout(std430, binding = 2) writeonly buffer Res { vec4 res[]; };       // (H, W, 2), the same records
uniform ivec2 size;  // output W, H

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= size.x || p.y >= size.y) return;
    int sw = size.x * N;
    vec4 col = vec4(0.0);
    float n_valid = 0.0, depth_sum = 0.0, n_hit = 0.0, best = -1.0;
    vec4 frag = vec4(0.0, -1.0, 0.0, 0.0);
    for (int j = 0; j < N; ++j) {
        int row = (p.y * N + j) * sw + p.x * N;
        for (int i = 0; i < N; ++i) {
            int q = row + i;
            bool ok = map_dirs[q].w > 0.5;
            vec4 c = ok ? sub[2 * q] : vec4(0.0);
            vec4 f = sub[2 * q + 1];
            n_valid += ok ? 1.0 : 0.0;
            col += c;
            if (c.w > 0.0) {
                depth_sum += f.x;
                n_hit += 1.0;
            }
            if (c.w > best) {
                best = c.w;
                frag = f;
            }
        }
    }
    int o = p.y * size.x + p.x;
    res[2 * o] = col / max(n_valid, 1.0);
    frag.x = n_hit > 0.0 ? depth_sum / n_hit : 0.0;
    res[2 * o + 1] = frag;
}
