// Full dome [F] eq. (30) in the OpenCV frame, picture -> direction (numpy twin: toolkit/projection/dome.py).
#include "projection/common.glsl"

// p[0] = (aov_scale.x, aov_scale.y, theta_max, offset), p[1] = (cos tilt, sin tilt, 0, 0)
vec4 vstk_dome_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    vec2 g = vstk_st_to_f(st, p[0].xy);
    float r = length(g);
    float tmax = p[0].z;
    float theta = r * tmax;
    float s_over = r < 1e-20 ? tmax : sin(theta) / r;
    float x = g.x * s_over, y = -cos(theta), z = g.y * s_over - p[0].w;
    float ca = p[1].x, sa = p[1].y;
    return vstk_finish(vec3(x, y * ca + z * sa, -y * sa + z * ca), r <= 1.0);
}

// direction -> picture (twin: FullDome._project_f); v unit
vec3 vstk_dome_project(vec3 v, vec4 p[4]) {
    float ca = p[1].x, sa = p[1].y, o = p[0].w, tmax = p[0].z;
    float y = v.y * ca - v.z * sa;
    float z = v.y * sa + v.z * ca;
    float lam = -o * z + sqrt(max(o * o * z * z - o * o + 1.0, 0.0));
    vec3 w = normalize(vec3(lam * v.x, lam * y, lam * z + o));
    float rho = length(w.xz);
    float r = vstk_atan2(rho, -w.y) / tmax;
    bool ok = lam > 0.0 && r <= 1.0 + 1e-6;
    vec2 g = rho > 0.0 ? w.xz * (r / rho) : (w.y > 0.0 ? vec2(r, 0.0) : vec2(0.0));
    return vstk_inside(vstk_f_to_st(g, p[0].xy), ok);
}
