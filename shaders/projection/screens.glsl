// n-screen array (36) and VR side by side (37), picture -> direction
// (numpy twin: toolkit/projection/screens.py).
#include "projection/common.glsl"

// p[0] = (n, Ω_h rad, tan(Ω_h/2), sub-picture aspect W/(n H))
vec4 vstk_nscreen_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    float n = p[0].x;
    float x = n * st.x;
    float i = clamp(floor(x), 0.0, n - 1.0);
    float fx = (2.0 * (x - i) - 1.0) * p[0].z;
    float fy = (2.0 * st.y - 1.0) / p[0].w * p[0].z;
    float yaw = (i + 0.5 * (1.0 - n)) * p[0].y;
    float c = cos(yaw), s = sin(yaw);
    return vstk_finish(vec3(fx * c + s, fy, -fx * s + c), true);
}

// p[0] = (cot(Ω_v/2), ipd, k1, k2), p[1] = (1 + k1 + k2, r_max, 2 W / H, 0)
vec4 vstk_vr_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    bool right = st.x >= 0.5;
    float centre = 0.5 + (right ? 0.5 : -0.5) * p[0].y;
    float fx = (st.x - centre) * p[1].z;
    float fy = 2.0 * st.y - 1.0;
    float r = length(vec2(fx, fy));
    float r2 = r * r;
    float g = (1.0 + p[0].z * r2 + p[0].w * r2 * r2) / p[1].x;
    return vstk_finish(vec3(fx * g, fy * g, p[0].x), r <= p[1].y);
}
