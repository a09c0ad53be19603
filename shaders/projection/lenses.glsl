// [S] §3.1 sphere lens, ellipsoid lens, oblique plane; off-axis screen; picture -> direction
// (numpy twins: toolkit/projection/lenses.py, toolkit/projection/offaxis.py).
#include "projection/common.glsl"

// |u|^2 = A (2s-1)^2 + B (2t-1)^2 in double, A and B given as float hi + lo in p[2] (see gl._rim_terms)
double vstk_rim_u2(dvec2 st_d, vec4 p2) {
    dvec2 uw = 2.0lf * st_d - 1.0lf;
    return (double(p2.x) + double(p2.y)) * uw.x * uw.x + (double(p2.z) + double(p2.w)) * uw.y * uw.y;
}

// p[0] = (aov_scale.x, aov_scale.y, sin(fov/2), 0), p[2] = rim terms
vec4 vstk_spherelens_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    dvec2 u = (2.0lf * st_d - 1.0lf) * dvec2(p[0].xy) * double(p[0].z);
    double q = 1.0lf - vstk_rim_u2(st_d, p[2]);  // in double: the rim amplifies rounding
    return vstk_finish(vec3(vec2(u), float(sqrt(max(q, 0.0lf)))), q >= -2.0e-7lf);
}

// p[0] = (aov_scale.x, aov_scale.y, c, c/a), p[1] = (b/a, a, b, 0), p[2] = rim terms
vec4 vstk_ellipsoid_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    dvec2 fd = (2.0lf * st_d - 1.0lf) * dvec2(p[0].xy);
    vec2 f = vec2(fd);
    double q = 1.0lf - vstk_rim_u2(st_d, p[2]);  // in double: the rim amplifies rounding
    return vstk_finish(vec3(f.x * p[0].w, f.y * p[0].w / p[1].x, float(sqrt(max(q, 0.0lf)))), q >= -2.0e-7lf);
}

// P / d = k + (2s-1) A + (2t-1) B in double, p[0].xyz + p[1].xyz = A, p[2].xyz + p[3].xyz = B (hi + lo);
// A = sx tan(fov/2) l, B = sy tan(fov/2) m (see gl.gl_params)
vec4 vstk_oblique_unproject(dvec2 st_d, vec4 p[4]) {
    dvec2 uw = 2.0lf * st_d - 1.0lf;
    dvec3 a = dvec3(p[0].xyz) + dvec3(p[1].xyz), b = dvec3(p[2].xyz) + dvec3(p[3].xyz);
    dvec3 q = dvec3(0.0lf, 0.0lf, 1.0lf) + uw.x * a + uw.y * b;
    double n = length(q);
    return n > 0.0lf ? vec4(vec3(q / n), 1.0) : vec4(0.0);
}

// p[0].xyz = top-left corner, p[1].xyz = br - bl (along s), p[2].xyz = bl - tl (along t), p[3].xyz = eye
vec4 vstk_offaxis_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    vec3 q = (p[0].xyz - p[3].xyz) + st.x * p[1].xyz + st.y * p[2].xyz;
    return vstk_finish(q, true);
}

// direction -> picture (twins: SphereFisheye/EllipsoidLens/ObliquePlane._project_f, OffAxisScreen.project)
vec3 vstk_spherelens_project(vec3 v, vec4 p[4]) {
    return vstk_inside(vstk_f_to_st(v.xy / p[0].z, p[0].xy), v.z >= 0.0);
}

// p[1] = (b/a, a, b, 0)
vec3 vstk_ellipsoid_project(vec3 v, vec4 p[4]) {
    float n = length(vec3(p[1].y * v.x, p[1].z * v.y, v.z));
    vec2 f = vec2(v.x, p[1].x * v.y) / (n * p[0].w);
    return vstk_inside(vstk_f_to_st(f, p[0].xy), v.z >= 0.0 && n > 0.0);
}

// (project packing) p[0] = (aov_scale.x, aov_scale.y, d, d tan(fov/2)), p[1].xyz = l, p[2].xyz = m, p[3].xyz = n
vec3 vstk_oblique_project(vec3 v, vec4 p[4]) {
    vec3 l = p[1].xyz, m = p[2].xyz, n = p[3].xyz;
    float d = p[0].z;
    float npd = dot(v, n);
    bool ok = npd * sign(n.z) > 1e-7;
    float lam = d * n.z / npd;
    vec2 f = vec2(lam * dot(v, l) - d * l.z, lam * dot(v, m) - d * m.z) / p[0].w;
    return vstk_inside(vstk_f_to_st(f, p[0].xy), ok);
}

// (project packing) p[0] = (a, s0), p[1] = (b, t0), p[2] = (n, dist): a, b the dual basis of the screen
vec3 vstk_offaxis_project(vec3 v, vec4 p[4]) {
    float den = dot(v, p[2].xyz);
    bool ok = den * sign(p[2].w) > 1e-7;
    float lam = p[2].w / den;
    vec2 st = vec2(p[0].w + lam * dot(p[0].xyz, v), p[1].w + lam * dot(p[1].xyz, v));
    return vstk_inside(st, ok);
}
