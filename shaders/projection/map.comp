#version 430
// Perspective map: one unit direction per pixel, rows [u_row0, u_row0 + u_rows) of a (W, H) picture.
// Output: SSBO of vec4 (x, y, z, valid) per pixel, row-major within the chunk.
#include "projection/models.glsl"

layout(local_size_x = 16, local_size_y = 8) in;
layout(std430, binding = 0) buffer Out { vec4 dirs[]; };

uniform ivec2 u_size;
uniform int u_row0;
uniform int u_rows;
uniform int u_model;
uniform vec4 u_p[4];

void main() {
    ivec2 g = ivec2(gl_GlobalInvocationID.xy);
    if (g.x >= u_size.x || g.y >= u_rows) return;
    dvec2 st = (dvec2(double(g.x), double(u_row0 + g.y)) + 0.5lf) / dvec2(u_size);
    vec4 p[4] = u_p;
    dirs[g.y * u_size.x + g.x] = vstk_unproject(u_model, st, p);
}
