#version 430
// Map-only update (per viewer move): v = normalize(S - O) W' from one packed RGBA32UI texel into one
// RGBA32F target. Drawn over the lit-tile spans only (maps/viewer_spans.vert); the rest of the
// target was cleared once. The brightness does not depend on the eye and is not recomputed here.
// Compile-time switches (each measured: a uniform matrix product costs ~30% on llvmpipe):
// VSTK_USE_NORMAL 0|1 (the lit-side test), VSTK_ROTATE 0|1 (the W' product of eq. 34a).
#include "maps/viewer.glsl"
layout(binding = 0) uniform usampler2D u_packed;
layout(location = 0) out vec4 out_map;

#ifndef VSTK_USE_NORMAL
#define VSTK_USE_NORMAL 1
#define VSTK_ROTATE 1
#endif

uniform vec3 u_eye;
uniform mat3 u_rotation;

void main() {
    vec4 v = vstk_viewer_dir_packed(texelFetch(u_packed, ivec2(gl_FragCoord.xy), 0), u_eye, VSTK_USE_NORMAL != 0);
#if VSTK_ROTATE
    v.xyz = v.xyz * u_rotation;
#endif
    out_map = v;
}
