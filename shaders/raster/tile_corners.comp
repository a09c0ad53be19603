#version 430
// The pixel-centre corners of every finest-level tile and how far the tile's directions leave their
// bilinear patch: for the finest binning level's edge test (bin_refine.comp, CORNERS). numpy twin:
// toolkit/raster/binning.py tile_corners.
// Per tile of w x h pixels: c00, c10, c01, c11 the directions of its corner pixels (x0, y0), (x0 + w - 1, y0),
// (x0, y0 + h - 1), (x0 + w - 1, y0 + h - 1), and eps = max over its valid pixels of |G - B|, B the
// bilinear mix of the corners at the pixel's place (u = i / (w - 1), v = j / (h - 1)), plus 2e-6 for
// float32. Then for every unit n: G . n = B . n + (G - B) . n <= max_k c_k . n + eps (B . n is a convex
// combination of the c_k . n): a conservative bound of the tile's largest G . n, exact where the map
// is bilinear over the tile, unlike a cone around it. eps = 8 (no bound) where a corner pixel is invalid.
// Then also the tile's four edge planes through the origin, m = normalize(c_a x c_b) for the corner pairs
// (00, 10), (10, 11), (11, 01), (01, 00), oriented towards the other corners, each with L = min_k c_k . m
// - eps: every pixel of the tile has G . m >= L (the same argument); L = -2 (no bound) for a degenerate
// edge (a tile one pixel wide) or without a corner bound.
// Record: 8 vec4 a tile, (c00, eps), (c10, 0), (c01, 0), (c11, 0), then (m, L) of the four edges.
// One invocation per tile.
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer MapBuf { vec4 map_px[]; };
layout(std430, binding = 2) writeonly buffer Corners { vec4 corners[]; };
uniform ivec2 size;     // map (W, H)
uniform int tile;       // tile size in pixels
uniform ivec2 ntiles;   // (tx, ty)

void main() {
    int t = int(gl_GlobalInvocationID.x);
    if (t >= ntiles.x * ntiles.y) return;
    int ty = t / ntiles.x, tx = t - ty * ntiles.x;
    int x0 = tx * tile, y0 = ty * tile;
    int w = min(x0 + tile, size.x) - x0, h = min(y0 + tile, size.y) - y0;
    vec4 c00 = map_px[y0 * size.x + x0], c10 = map_px[y0 * size.x + x0 + w - 1];
    vec4 c01 = map_px[(y0 + h - 1) * size.x + x0], c11 = map_px[(y0 + h - 1) * size.x + x0 + w - 1];
    float eps = 0.0;
    bool ok = c00.w > 0.5 && c10.w > 0.5 && c01.w > 0.5 && c11.w > 0.5;
    if (ok) {
        for (int j = 0; j < h; ++j) {
            float v = h > 1 ? float(j) / float(h - 1) : 0.0;
            for (int i = 0; i < w; ++i) {
                vec4 m = map_px[(y0 + j) * size.x + x0 + i];
                if (m.w > 0.5) {
                    float u = w > 1 ? float(i) / float(w - 1) : 0.0;
                    vec3 b = mix(mix(c00.xyz, c10.xyz, u), mix(c01.xyz, c11.xyz, u), v);
                    eps = max(eps, length(m.xyz - b));
                }
            }
        }
    }
    eps = ok ? eps + 2e-6 : 8.0;
    corners[8 * t] = vec4(c00.xyz, eps);
    corners[8 * t + 1] = vec4(c10.xyz, 0.0);
    corners[8 * t + 2] = vec4(c01.xyz, 0.0);
    corners[8 * t + 3] = vec4(c11.xyz, 0.0);
    vec3 c[4] = vec3[4](c00.xyz, c10.xyz, c11.xyz, c01.xyz);  // around the tile
    for (int e = 0; e < 4; ++e) {
        vec3 a = c[e], b = c[(e + 1) % 4];
        vec3 m = cross(a, b);
        float lm = length(m);
        m = lm > 0.0 ? m / lm : vec3(0.0);
        float lo = min(min(dot(c[0], m), dot(c[1], m)), min(dot(c[2], m), dot(c[3], m)));
        float hi = max(max(dot(c[0], m), dot(c[1], m)), max(dot(c[2], m), dot(c[3], m)));
        if (-lo > hi) {  // towards the other corners
            m = -m;
            lo = -hi;
        }
        bool usable = ok && lm > 1e-7;
        corners[8 * t + 4 + e] = vec4(m, usable ? lo - eps : -2.0);
    }
}
