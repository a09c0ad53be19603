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
// Record: 4 vec4 a tile, (c00, eps), (c10, 0), (c01, 0), (c11, 0). One invocation per tile.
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
    corners[4 * t] = vec4(c00.xyz, ok ? eps + 2e-6 : 8.0);
    corners[4 * t + 1] = vec4(c10.xyz, 0.0);
    corners[4 * t + 2] = vec4(c01.xyz, 0.0);
    corners[4 * t + 3] = vec4(c11.xyz, 0.0);
}
