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

// p[0] = (cot(Ω_v/2), ipd, k1, k2), p[1] = (1 + k1 + k2, r_max, 2 W / H, right eye?),
// p[2] = (rd_max, S hi, S lo, C_left hi), p[3] = (C_left lo, C_right hi, C_right lo, 0) (see gl.gl_params)
vec4 vstk_vr_unproject(dvec2 st_d, vec4 p[4]) {
    bool right = st_d.x >= 0.5lf;
    // f'x = s S - C with S = p[2].y + p[2].z, C = p[2].w + p[3].x (left) or p[3].y + p[3].z (right)
    double big_c = right ? double(p[3].y) + double(p[3].z) : double(p[2].w) + double(p[3].x);
    double fxd = st_d.x * (double(p[2].y) + double(p[2].z)) - big_c;
    double fyd = 2.0lf * st_d.y - 1.0lf;
    double r2 = fxd * fxd + fyd * fyd;
    // in double: 1 + k1 r^2 + k2 r^4 cancels near the fold of the radial law
    float g = float((1.0lf + double(p[0].z) * r2 + double(p[0].w) * r2 * r2) / double(p[1].x));
    return vstk_finish(vec3(float(fxd) * g, float(fyd) * g, p[0].x), sqrt(r2) <= double(p[1].y));
}

// direction -> picture (twin: NScreen.project); v unit
vec3 vstk_nscreen_project(vec3 v, vec4 p[4]) {
    int n = int(p[0].x + 0.5);
    for (int i = 0; i < n; ++i) {
        float yaw = (float(i) + 0.5 * (1.0 - float(n))) * p[0].y;
        float c = cos(yaw), s = sin(yaw);
        float lx = v.x * c - v.z * s, lz = v.x * s + v.z * c;
        if (lz <= 0.0) continue;
        float sl = 0.5 * (lx / lz / p[0].z + 1.0);
        float tl = 0.5 * (v.y / lz / p[0].z * p[0].w + 1.0);
        if (sl >= -1e-6 && sl <= 1.0 + 1e-6 && tl >= -1e-6 && tl <= 1.0 + 1e-6)
            return vstk_inside(vec2((float(i) + clamp(sl, 0.0, 1.0)) / float(n), tl), true);
    }
    return vec3(0.0);
}

// p[1].w = 1 for the right eye; p[2].x = largest invertible distorted radius (twin: VRSideBySide.project)
vec3 vstk_vr_project(vec3 v, vec4 p[4]) {
    if (v.z <= 0.0) return vec3(0.0);
    float k1 = p[0].z, k2 = p[0].w, norm = p[1].x, rmax = p[1].y;
    vec2 g = v.xy / v.z * p[0].x;
    float rd = length(g);
    if (rd > p[2].x) return vec3(0.0);
    // safeguarded Newton on the monotone radial law: keep the bracket [lo, hi]
    float lo = 0.0, hi = min(rmax, 1e6);
    for (int it = 0; it < 60 && rmax > 1e29; ++it) {  // no fold: grow hi until it brackets
        float h2 = hi * hi;
        if (hi * (1.0 + k1 * h2 + k2 * h2 * h2) / norm >= rd) break;
        hi *= 2.0;
    }
    float r = min(rd, hi);
    for (int it = 0; it < 40; ++it) {
        float r2 = r * r;
        float f = r * (1.0 + k1 * r2 + k2 * r2 * r2) / norm - rd;
        if (f <= 0.0) lo = r;
        if (f >= 0.0) hi = r;
        float d = (1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2) / norm;
        float nr = r - f / d;
        r = (nr > lo && nr < hi && d > 0.0) ? nr : 0.5 * (lo + hi);
    }
    float ratio = rd > 0.0 ? r / rd : norm;
    bool right = p[1].w > 0.5;
    float centre = 0.5 + (right ? 0.5 : -0.5) * p[0].y;
    vec2 st = vec2(centre + g.x * ratio / p[1].z, 0.5 * (g.y * ratio + 1.0));
    bool half_ok = right ? st.x >= 0.5 : st.x <= 0.5;
    return vstk_inside(st, half_ok);
}
