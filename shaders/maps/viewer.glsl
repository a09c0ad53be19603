// Viewer-dependent perspective map (FORMULAS.md eq. 34a) and brightness compensation (34b).
// numpy twins: toolkit/maps/viewer.py viewer_dir() and brightness_terms().

const float VSTK_EYE_EPS_M = 1e-6;

// normalize(S - O), with .w = 1 where valid: the eye is not at S and (if use_normal) S's lit side
// faces the eye. Invalid: vec4(0).
vec4 vstk_viewer_dir(vec3 s, vec3 eye, vec3 n, bool use_normal) {
    vec3 rel = s - eye;
    float d = length(rel);
    bool ok = d > VSTK_EYE_EPS_M;
    if (use_normal) ok = ok && dot(n, rel) < 0.0;
    return ok ? vec4(rel / d, 1.0) : vec4(0.0);
}

// Unnormalized compensation q = d^2 [inverse_square] / max(cos, min_cos) [incidence]
//                               / max(1 - vignetting * rho2, 1e-3) [vignetting > 0].
float vstk_brightness_q(float path_m, float cos_inc, float rho2, bool inverse_square, bool incidence,
                        float vignetting, float min_cos) {
    float q = 1.0;
    if (inverse_square) q *= path_m * path_m;
    if (incidence) q /= max(cos_inc, min_cos);
    if (vignetting > 0.0) q /= max(1.0 - vignetting * rho2, 1e-3);
    return q;
}
