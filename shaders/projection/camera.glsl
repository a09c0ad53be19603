// Calibrated lenses as perspective models (numpy twin: toolkit/projection/camera.py).
// Intrinsics in picture units: p[0] = (fx/W, fy/H, (cx+0.5)/W, (cy+0.5)/H), so that the normalized
// coordinate is (st - p[0].zw) / p[0].xy.
#include "projection/distortion.glsl"
#include "projection/kannala_brandt.glsl"

// p[1..3] = distortion coefficients (distortion.glsl layout); model 0 OpenCV, 1 seed
vec4 vstk_pinhole_unproject(dvec2 st_d, vec4 p[4], int model) {
    vec2 xy = (vec2(st_d) - p[0].zw) / p[0].xy;
    vec4 c[3] = vec4[3](p[1], p[2], p[3]);
    vec3 u = vstk_undistort(model, xy, c);
    return vstk_finish(vec3(u.xy, 1.0), u.z > 0.5);
}

vec3 vstk_pinhole_project(vec3 v, vec4 p[4], int model) {
    if (v.z <= 0.0) return vec3(0.0);
    vec4 c[3] = vec4[3](p[1], p[2], p[3]);
    mat2 j;
    bool ok;
    vec2 d = vstk_distort_j(model, v.xy / v.z, c, j, ok);
    return vstk_inside(d * p[0].xy + p[0].zw, ok && determinant(j) > 0.0);
}

// p[0] as above, p[1] = (k1..k4), p[2] = (theta_max, theta_d_max)
vec4 vstk_fisheye_camera_unproject(dvec2 st_d, vec4 p[4]) {
    vec4 kb[3] = vec4[3](p[0], p[1], p[2]);
    return vstk_kb_unproject(vec2(st_d), kb);
}

vec3 vstk_fisheye_camera_project(vec3 v, vec4 p[4]) {
    vec4 kb[3] = vec4[3](p[0], p[1], p[2]);
    vec3 uv = vstk_kb_project(v, kb);
    return vstk_inside(uv.xy, uv.z > 0.5);
}
