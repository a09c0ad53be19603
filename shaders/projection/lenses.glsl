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

// p[3].xyz = n
vec3 vstk_oblique_project(vec3 v, vec4 p[4]) {
    vec3 l = p[1].xyz, m = p[2].xyz, n = p[3].xyz;
    float d = p[0].z;
    float npd = dot(v, n);
    bool ok = npd * sign(n.z) > 1e-7;
    float lam = d * n.z / npd;
    vec2 f = vec2(lam * dot(v, l) - d * l.z, lam * dot(v, m) - d * m.z) / p[0].w;
    return vstk_inside(vstk_f_to_st(f, p[0].xy), ok);
}

vec3 vstk_offaxis_project(vec3 v, vec4 p[4]) {
    vec3 tl = p[0].xyz, u = p[1].xyz, w = p[2].xyz, eye = p[3].xyz;
    vec3 nrm = normalize(cross(u, w));
    float dist = dot(tl - eye, nrm);
    float den = dot(v, nrm);
    bool ok = den * sign(dist) > 1e-7;
    vec3 q = eye + (dist / den) * v - tl;
    float uu = dot(u, u), uw = dot(u, w), ww = dot(w, w);
    float det = uu * ww - uw * uw;
    vec2 rhs = vec2(dot(q, u), dot(q, w));
    vec2 st = vec2(ww * rhs.x - uw * rhs.y, -uw * rhs.x + uu * rhs.y) / det;
    return vstk_inside(st, ok);
}
