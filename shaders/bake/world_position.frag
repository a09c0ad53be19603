#version 430
in vec3 v_world;
uniform float u_surface_id;     // venue surface index + 1
layout(location = 0) out vec4 out_world;   // S.xyz, 1
layout(location = 1) out vec4 out_id;      // id, front-facing (1) or back (0)
void main() {
    out_world = vec4(v_world, 1.0);
    out_id = vec4(u_surface_id, gl_FrontFacing ? 1.0 : 0.0, 0.0, 1.0);
}
