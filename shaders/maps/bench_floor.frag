#version 430
// Benchmark floors of a full-screen fragment pass on this renderer (toolkit/bench/cases_live.py):
// VSTK_FLOOR 0 writes a constant RGBA32F texel, 1 copies one RGBA32F texel per pixel.
layout(binding = 0) uniform sampler2D u_src;
layout(location = 0) out vec4 out_color;
void main() {
#if VSTK_FLOOR == 0
    out_color = vec4(1.0, 2.0, 3.0, 1.0);
#else
    out_color = texelFetch(u_src, ivec2(gl_FragCoord.xy), 0);
#endif
}
