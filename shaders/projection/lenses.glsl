// [S] §3.1 sphere lens, ellipsoid lens, oblique plane; off-axis screen; picture -> direction
// (numpy twins: toolkit/projection/lenses.py, toolkit/projection/offaxis.py).
#include "projection/common.glsl"

// p[0] = (aov_scale.x, aov_scale.y, sin(fov/2), 0)
vec4 vstk_spherelens_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    dvec2 u = (2.0lf * st_d - 1.0lf) * dvec2(p[0].xy) * double(p[0].z);
    double q = 1.0lf - dot(u, u);  // in double: the rim amplifies rounding
    return vstk_finish(vec3(vec2(u), float(sqrt(max(q, 0.0lf)))), q >= -2.0e-7lf);
}

// p[0] = (aov_scale.x, aov_scale.y, c, c/a), p[1] = (b/a, 0, 0, 0)
vec4 vstk_ellipsoid_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    dvec2 fd = (2.0lf * st_d - 1.0lf) * dvec2(p[0].xy);
    vec2 f = vec2(fd);
    dvec2 u = fd * double(p[0].z);
    double q = 1.0lf - dot(u, u);  // in double: the rim amplifies rounding
    return vstk_finish(vec3(f.x * p[0].w, f.y * p[0].w / p[1].x, float(sqrt(max(q, 0.0lf)))), q >= -2.0e-7lf);
}

// p[0] = (aov_scale.x, aov_scale.y, d, d tan(fov/2)), p[1].xyz = l, p[2].xyz = m
vec4 vstk_oblique_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    vec2 f = vstk_st_to_f(st, p[0].xy) * p[0].w;
    return vstk_finish(vec3(0.0, 0.0, p[0].z) + f.x * p[1].xyz + f.y * p[2].xyz, true);
}

// p[0].xyz = top-left corner, p[1].xyz = br - bl (along s), p[2].xyz = bl - tl (along t), p[3].xyz = eye
vec4 vstk_offaxis_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    vec3 q = (p[0].xyz - p[3].xyz) + st.x * p[1].xyz + st.y * p[2].xyz;
    return vstk_finish(q, true);
}
