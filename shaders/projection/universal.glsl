// Universal perspective [F] eq. (24), picture -> direction (numpy twin: toolkit/projection/universal.py).
#include "projection/common.glsl"

// |k| below this uses the k^2 series (float32: the O(k^4) remainder is < 1e-10 relative)
const float VSTK_SERIES_K = 1e-3;

// theta(R) of eq. (24) (twin: universal.theta_of_r); ck = tan(k h) (k > 0) or sin(k h) (k < 0), from float64
float vstk_theta_of_r(float r, float k, float h, float ck, out bool ok) {
    ok = true;
    float theta;
    if (abs(k) < VSTK_SERIES_K) {
        float c = (1.0 - r * r) * (k * h) * (k * h);
        theta = r * h * (1.0 + (k >= 0.0 ? c / 3.0 : -c / 6.0));
    } else if (k > 0.0) {
        theta = vstk_atan2(ck * r, 1.0) / k;
    } else {
        float x = ck * r;
        ok = abs(x) <= 1.0 + 2.0e-7;
        theta = vstk_asin(x) / k;
    }
    ok = ok && theta <= VSTK_PI * (1.0 + 2.0e-7);
    return min(theta, VSTK_PI);
}

// p[0] = (aov_scale.x, aov_scale.y, k, h), p[1] = (l, m, dtheta/dR at 0, ck = tan(k h) if k > 0 else sin(k h)),
// k < 0: p[2] = (A hi, A lo, B hi, B lo) with A = (ck sx)^2, B = l (ck sy)^2 (the asin argument squared)
vec4 vstk_universal_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    dvec2 fd = (2.0lf * st_d - 1.0lf) * dvec2(p[0].xy);
    vec2 f = vec2(fd);
    float k = p[0].z, h = p[0].w, l = p[1].x, m = p[1].y, t0 = p[1].z;
    double rd = sqrt(fd.x * fd.x + double(l) * fd.y * fd.y);
    float r = float(rd);
    bool ok = true;
    float theta;
    if (k <= -VSTK_SERIES_K) {
        // asin(x) near |x| = 1 (the image circle): x^2 = A u^2 + B w^2 in double, A and B as hi + lo
        dvec2 uw = 2.0lf * st_d - 1.0lf;
        double x2 = (double(p[2].x) + double(p[2].y)) * uw.x * uw.x + (double(p[2].z) + double(p[2].w)) * uw.y * uw.y;
        ok = x2 <= 1.0lf + 4.0e-7lf;
        theta = vstk_atan2(float(sqrt(x2)), float(sqrt(max(1.0lf - x2, 0.0lf)))) / -k;
    } else {
        theta = vstk_theta_of_r(r, k, h, p[1].w, ok);
    }
    ok = ok && theta <= VSTK_PI * (1.0 + 2.0e-7);
    float s_over_r = r < 1e-20 ? t0 : sin(theta) / r;
    return vstk_finish(vec3(f.x * s_over_r, f.y * s_over_r / m, cos(theta)), ok);
}

// direction -> picture, the exact inverse of eq. (24) (twin: UniversalModel._project_f); v unit
vec3 vstk_universal_project(vec3 v, vec4 p[4]) {
    float k = p[0].z, h = p[0].w, l = p[1].x, m = p[1].y, t0 = p[1].z, ck = p[1].w;
    vec3 w = vec3(v.x, m * v.y, v.z);
    float rho = sqrt(w.x * w.x + l * w.y * w.y);
    float n = length(vec2(rho, w.z));
    float theta = vstk_atan2(rho, w.z);
    bool ok = n > 0.0;
    float r;
    if (abs(k) < VSTK_SERIES_K) {
        float c = k * k * (theta * theta - h * h);
        r = theta / h * (1.0 + (k >= 0.0 ? c / 3.0 : -c / 6.0));
    } else if (k > 0.0) {
        ok = ok && k * theta < 0.5 * VSTK_PI;
        r = tan(k * theta) / ck;
    } else {
        ok = ok && -k * theta <= 0.5 * VSTK_PI * (1.0 + 2e-7);
        r = sin(k * theta) / ck;
    }
    bool near = rho <= 1e-7 * n;
    bool axis = length(w.xy) <= 1e-7 * n;
    bool ring = axis && w.z <= 0.0;
    ok = ok && !(near && !axis && w.z <= 0.0);
    vec2 f;
    if (ring) {
        f = vec2(r, 0.0);
        ok = ok && l > 0.0;
    } else if (near) {
        f = w.xy / (t0 * n);
    } else {
        f = w.xy * (r / rho);
    }
    return vstk_inside(vstk_f_to_st(f, p[0].xy), ok);
}
