// Lens distortion on normalized camera coordinates (numpy twin: toolkit/projection/distortion.py).
// OpenCV coefficients in c[3] = (k1, k2, k3, k4), (k5, k6, p1, p2), (s1, s2, s3, s4);
// seed eq. (38) coefficients in c[3] = (k1, k2, k3, k4), (px, py, q1, q2), unused.

// distorted xy and the Jacobian d xy' / d xy (columns: d/dx, d/dy); ok = false at a denominator pole
vec2 vstk_opencv_distort_j(vec2 xy, vec4 c[3], out mat2 jac, out bool ok) {
    float k1 = c[0].x, k2 = c[0].y, k3 = c[0].z, k4 = c[0].w, k5 = c[1].x, k6 = c[1].y, p1 = c[1].z, p2 = c[1].w;
    float s1 = c[2].x, s2 = c[2].y, s3 = c[2].z, s4 = c[2].w;
    float x = xy.x, y = xy.y, r2 = x * x + y * y;
    float a = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    float b = 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6));
    float da = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
    float db = k4 + r2 * (2.0 * k5 + 3.0 * k6 * r2);
    ok = b > 1e-6;
    b = ok ? b : 1.0;
    float g = a / b, dg = (da * b - a * db) / (b * b);
    vec2 d = vec2(x * g + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) + s1 * r2 + s2 * r2 * r2,
                  y * g + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y + s3 * r2 + s4 * r2 * r2);
    jac = mat2(g + 2.0 * x * x * dg + 2.0 * p1 * y + 6.0 * p2 * x + 2.0 * s1 * x + 4.0 * s2 * r2 * x,   // d x'/dx
               2.0 * x * y * dg + 2.0 * p1 * x + 2.0 * p2 * y + 2.0 * s3 * x + 4.0 * s4 * r2 * x,       // d y'/dx
               2.0 * x * y * dg + 2.0 * p1 * x + 2.0 * p2 * y + 2.0 * s1 * y + 4.0 * s2 * r2 * y,       // d x'/dy
               g + 2.0 * y * y * dg + 6.0 * p1 * y + 2.0 * p2 * x + 2.0 * s3 * y + 4.0 * s4 * r2 * y);  // d y'/dy
    return d;
}

vec2 vstk_seed_distort_j(vec2 xy, vec4 c[3], out mat2 jac, out bool ok) {
    float x = xy.x, y = xy.y, r = x * x + y * y;
    vec4 k = c[0];
    float poly = r * (k.x + r * (k.y + r * (k.z + r * k.w)));
    float dpoly = k.x + r * (2.0 * k.y + r * (3.0 * k.z + r * 4.0 * k.w));
    float px = c[1].x, py = c[1].y, q1 = c[1].z, q2 = c[1].w;
    float g = 1.0 + poly + px * x + py * y;
    ok = true;
    jac = mat2(g + x * (2.0 * x * dpoly + px) + 2.0 * q1 * x, y * (2.0 * x * dpoly + px) + 2.0 * q2 * x,
               x * (2.0 * y * dpoly + py) + 2.0 * q1 * y, g + y * (2.0 * y * dpoly + py) + 2.0 * q2 * y);
    return vec2(x * g + q1 * r, y * g + q2 * r);
}

// model 0 = OpenCV, 1 = seed
vec2 vstk_distort_j(int model, vec2 xy, vec4 c[3], out mat2 jac, out bool ok) {
    return model == 0 ? vstk_opencv_distort_j(xy, c, jac, ok) : vstk_seed_distort_j(xy, c, jac, ok);
}

// forward: vec3(distorted xy, valid)
vec3 vstk_distort(int model, vec2 xy, vec4 c[3]) {
    mat2 j;
    bool ok;
    vec2 d = vstk_distort_j(model, xy, c, j, ok);
    return ok ? vec3(d, 1.0) : vec3(0.0);
}

// inverse by Newton from the distorted point (fixed 12 steps, float32): vec3(xy, valid); valid needs
// the residual below 1e-5 (relative) and a positive Jacobian determinant (the unfolded branch)
vec3 vstk_undistort(int model, vec2 target, vec4 c[3]) {
    vec2 xy = target;
    mat2 j;
    bool ok = true;
    for (int it = 0; it < 12; ++it) {
        vec2 d = vstk_distort_j(model, xy, c, j, ok);
        float det = determinant(j);
        if (!ok || abs(det) < 1e-20) break;
        vec2 step = inverse(j) * (d - target);
        if (length(step) > 0.5 * (1.0 + length(xy))) step *= 0.5 * (1.0 + length(xy)) / length(step);
        xy -= step;
    }
    vec2 d = vstk_distort_j(model, xy, c, j, ok);
    ok = ok && length(d - target) <= 1e-5 * (1.0 + length(target)) && determinant(j) > 0.0
         && !any(isnan(xy)) && !any(isinf(xy));
    return ok ? vec3(xy, 1.0) : vec3(0.0);
}
