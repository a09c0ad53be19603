#version 430
// The output of tiles with an empty primitive list (raster.comp runs only for listed tiles): nothing.
#ifndef TILE
#define TILE 16
#endif
layout(local_size_x = TILE, local_size_y = TILE) in;
layout(std430, binding = 14) readonly buffer PassTiles { ivec4 pass_tiles[]; };  // (tile, ...)
layout(std430, binding = 7) writeonly buffer Out { vec4 outbuf[]; };
layout(std430, binding = 8) writeonly buffer OutN { vec4 outnrm[]; };
uniform ivec2 size;
uniform int tiles_x;
uniform int tile_base;

void main() {
    int tile = pass_tiles[tile_base + int(gl_WorkGroupID.x)].x;
    ivec2 pxy = ivec2(tile % tiles_x, tile / tiles_x) * TILE + ivec2(gl_LocalInvocationID.xy);
    if (pxy.x >= size.x || pxy.y >= size.y) return;
    int pix = pxy.y * size.x + pxy.x;
    outbuf[2 * pix] = vec4(0.0);
    outbuf[2 * pix + 1] = vec4(0.0, -1.0, 0.0, 0.0);
#if NEED_NORMAL
    outnrm[pix] = vec4(0.0);
#endif
}
