// Step functions [F (2)-(3)]; numpy twin: toolkit/raster/steps.py and fragments.edge_step.
// STEP: 0 bstep, 1 pstep, 2 gpstep.  RAMP: 0 gradient length, 1 fwidth.
#ifndef STEP
#define STEP 1
#endif
#ifndef RAMP
#define RAMP 0
#endif

float vs_ramp_width(float gx, float gy) {
#if RAMP == 0
    return sqrt(gx * gx + gy * gy);
#else
    return abs(gx) + abs(gy);
#endif
}

// 1 / the ramp width (0 where the width is 0): one inverse square root, no division
float vs_ramp_scale(float gx, float gy) {
#if RAMP == 0
    float w2 = gx * gx + gy * gy;
    return w2 > 0.0 ? inversesqrt(w2) : 0.0;
#else
    float w = abs(gx) + abs(gy);
    return w > 0.0 ? 1.0 / w : 0.0;
#endif
}

// g == 0 goes to the edge whose normal has its first non-zero component positive (watertight bstep)
bool vs_tie_break(vec3 n) {
    return n.x > 0.0 || (n.x == 0.0 && (n.y > 0.0 || (n.y == 0.0 && n.z > 0.0)));
}

// the hard, watertight test of bstep (internal edges of a mesh under pstep / gpstep)
float vs_hard_step(float g, bool tie) {
    return (g > 0.0 || (g == 0.0 && tie)) ? 1.0 : 0.0;
}

float vs_edge_step(float g, float gx, float gy, float delta, bool tie) {
#if STEP == 0
    return (g > 0.0 || (g == 0.0 && tie)) ? 1.0 : 0.0;
#elif STEP == 1
    float s = vs_ramp_scale(gx, gy);
    return s > 0.0 ? clamp(g * s + 0.5, 0.0, 1.0) : (g > 0.0 ? 1.0 : 0.0);
#else
    // delta 0 (a map without derivatives: constant, or one pixel): the hard test, as pstep's zero width
    return delta > 0.0 ? clamp(delta * g + 0.5, 0.0, 1.0) : ((g > 0.0 || (g == 0.0 && tie)) ? 1.0 : 0.0);
#endif
}
