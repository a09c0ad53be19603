#version 430
// Triangles of the lit-tile spans, given in pixels (corner at (0, 0)), for maps/viewer_map_only.frag.
in vec2 in_px;
uniform vec2 u_size;
void main() {
    gl_Position = vec4(in_px / u_size * 2.0 - 1.0, 0.0, 1.0);
}
