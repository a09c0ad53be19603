// Shared helpers of the perspective models (numpy twin: toolkit/projection/base.py).
// A model's unproject returns vec4(unit direction, 1) or vec4(0) where invalid: never NaN/Inf.

const float VSTK_PI = 3.14159265358979323846;

// normalize(v) with the validity folded in (twin: base.normalize)
vec4 vstk_finish(vec3 v, bool ok) {
    float n = length(v);
    ok = ok && n > 0.0 && !isinf(n) && !isnan(n);
    return ok ? vec4(v / n, 1.0) : vec4(0.0);
}

// picture coordinates -> AOV-scaled view coordinates (twin: ViewModel.st_to_f)
vec2 vstk_st_to_f(vec2 st, vec2 aov_scale) {
    return (2.0 * st - 1.0) * aov_scale;
}

// atan2 accurate to float32 rounding. GLSL's atan is not required to be accurate (llvmpipe's is off
// by 3e-6 rad, its asin by 4e-4); one correction step with sin/cos (accurate to 1e-7) fixes it:
// tan(theta - t) = (y cos t - x sin t) / (x cos t + y sin t). Numpy twin: np.arctan2.
float vstk_atan2(float y, float x) {
    if (x == 0.0 && y == 0.0) return 0.0;
    float t = atan(y, x);
    float c = cos(t), s = sin(t);
    return t + (y * c - x * s) / (x * c + y * s);
}

// asin through vstk_atan2 (x is clamped to [-1, 1]); 1 - x^2 as (1 - x)(1 + x) keeps the digits near 1.
float vstk_asin(float x) {
    x = clamp(x, -1.0, 1.0);
    return vstk_atan2(x, sqrt(max((1.0 - x) * (1.0 + x), 0.0)));
}

// picture coordinates inside [0, 1]^2 up to rounding, clamped (twin: base._inside); z = validity
vec3 vstk_inside(vec2 st, bool ok) {
    ok = ok && !any(isnan(st)) && !any(isinf(st)) && all(greaterThanEqual(st, vec2(-1e-6))) && all(lessThanEqual(st, vec2(1.0 + 1e-6)));
    return ok ? vec3(clamp(st, 0.0, 1.0), 1.0) : vec3(0.0);
}

// view coordinates -> picture coordinates (twin: ViewModel.f_to_st)
vec2 vstk_f_to_st(vec2 f, vec2 aov_scale) {
    return 0.5 * (f / aov_scale + 1.0);
}
