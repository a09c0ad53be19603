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

// g == 0 goes to the edge whose normal has its first non-zero component positive (watertight bstep)
bool vs_tie_break(vec3 n) {
    return n.x > 0.0 || (n.x == 0.0 && (n.y > 0.0 || (n.y == 0.0 && n.z > 0.0)));
}

// the hard, watertight test of bstep (internal edges of a mesh under pstep / gpstep)
float vs_hard_step(float g, bool tie) {
    return (g > 0.0 || (g == 0.0 && tie)) ? 1.0 : 0.0;
}

// the ramp moved one pixel inwards (the farther face of a fold; numpy twin: fragments.inner_step)
float vs_inner_step(float g, float gx, float gy, float delta) {
#if STEP == 2
    return clamp(delta * g - 0.5, 0.0, 1.0);
#else
    float w = vs_ramp_width(gx, gy);
    return w > 0.0 ? clamp(g / w - 0.5, 0.0, 1.0) : (g > 0.0 ? 1.0 : 0.0);
#endif
}

float vs_edge_step(float g, float gx, float gy, float delta, bool tie) {
#if STEP == 0
    return (g > 0.0 || (g == 0.0 && tie)) ? 1.0 : 0.0;
#elif STEP == 1
    float w = vs_ramp_width(gx, gy);
    return w > 0.0 ? clamp(g / w + 0.5, 0.0, 1.0) : (g > 0.0 ? 1.0 : 0.0);
#else
    return clamp(delta * g + 0.5, 0.0, 1.0);
#endif
}
