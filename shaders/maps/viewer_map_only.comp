#version 430
// Compute variant of maps/viewer_map_only.frag: one packed texel in, one RGBA32F texel out. Unlit
// pixels are skipped (the map was cleared once and they never change). Switches as in the .frag.
#include "maps/viewer.glsl"
#ifndef VSTK_LOCAL_X
#define VSTK_LOCAL_X 64
#define VSTK_LOCAL_Y 1
#endif
#ifndef VSTK_USE_NORMAL
#define VSTK_USE_NORMAL 1
#define VSTK_ROTATE 1
#endif
layout(local_size_x = VSTK_LOCAL_X, local_size_y = VSTK_LOCAL_Y) in;

layout(rgba32ui, binding = 0) readonly uniform uimage2D u_packed;
layout(rgba32f, binding = 1) writeonly uniform image2D u_map;

uniform vec3 u_eye;
uniform mat3 u_rotation;
uniform ivec2 u_size;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= u_size.x || p.y >= u_size.y) return;
    uvec4 t = imageLoad(u_packed, p);
    if (t.w == VSTK_UNLIT) return;
    vec4 v = vstk_viewer_dir_packed(t, u_eye, VSTK_USE_NORMAL != 0);
#if VSTK_ROTATE
    v.xyz = v.xyz * u_rotation;
#endif
    imageStore(u_map, p, v);
}
