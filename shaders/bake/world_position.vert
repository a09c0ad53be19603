#version 430
// World-position pass: rasterize venue meshes from a pinhole projector (FORMULAS.md eq. 34, the S pass).
// The clip matrix is built by toolkit.bake.gl.clip_from_world (its numpy twin and only source).
in vec3 in_position;   // world metres
uniform mat4 u_clip_from_world;
out vec3 v_world;
void main() {
    v_world = in_position;
    gl_Position = u_clip_from_world * vec4(in_position, 1.0);
}
