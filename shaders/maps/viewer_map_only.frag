#version 430
// Map-only update (per viewer move): v = normalize(S - O) W' from one packed RGBA32UI texel into one
// RGBA32F target. Drawn over the lit 8x8-tile spans only (maps/viewer_spans.vert); the rest of the
// target was cleared once. The brightness does not depend on the eye and is not recomputed here.
#include "maps/viewer.glsl"
layout(binding = 0) uniform usampler2D u_packed;
layout(location = 0) out vec4 out_map;

uniform vec3 u_eye;
uniform mat3 u_rotation;
uniform bool u_use_normal;

void main() {
    vec4 v = vstk_viewer_dir_packed(texelFetch(u_packed, ivec2(gl_FragCoord.xy), 0), u_eye, u_use_normal);
    out_map = vec4(v.xyz * u_rotation, v.w);
}
