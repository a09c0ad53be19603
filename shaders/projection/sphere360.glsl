// Curved panorama (29), equirectangular (31), cube map c6x1 (35), picture -> direction
// (numpy twin: toolkit/projection/sphere360.py).
#include "projection/common.glsl"

// p[0] = (Ω_h rad, H, 0, 0)
vec4 vstk_panorama_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    float fx = p[0].x * (st.x - 0.5);
    float fy = p[0].y * (st.y - 0.5);
    return vstk_finish(vec3(sin(fx), fy, cos(fx)), true);
}

// p[0] = (hfov rad, vfov rad, 0, 0)
vec4 vstk_equirect_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    float lam = p[0].x * (st.x - 0.5);
    float phi = 0.5 * VSTK_PI + p[0].y * (st.y - 0.5);
    float sp = sin(phi);
    return vstk_finish(vec3(sin(lam) * sp, -cos(phi), cos(lam) * sp), true);
}

// ffmpeg v360 faces r, l, u, d, f, b: axis, u (right), v (down) (twin: sphere360.CUBE_FACES)
const vec3 VSTK_CUBE_AXIS[6] = vec3[6](vec3(1, 0, 0), vec3(-1, 0, 0), vec3(0, -1, 0), vec3(0, 1, 0), vec3(0, 0, 1), vec3(0, 0, -1));
const vec3 VSTK_CUBE_U[6] = vec3[6](vec3(0, 0, -1), vec3(0, 0, 1), vec3(1, 0, 0), vec3(1, 0, 0), vec3(1, 0, 0), vec3(-1, 0, 0));
const vec3 VSTK_CUBE_V[6] = vec3[6](vec3(0, 1, 0), vec3(0, 1, 0), vec3(0, 0, 1), vec3(0, 0, -1), vec3(0, 1, 0), vec3(0, 1, 0));

// p[0].xyzw, p[1].xy = the face (index into rludfb) at each of the six slots
vec4 vstk_cubemap_unproject(dvec2 st_d, vec4 p[4]) {
    vec2 st = vec2(st_d);
    float x = 6.0 * st.x;
    int slot = int(clamp(floor(x), 0.0, 5.0));
    float order[6] = float[6](p[0].x, p[0].y, p[0].z, p[0].w, p[1].x, p[1].y);
    int face = int(order[slot] + 0.5);
    float uf = 2.0 * (x - float(slot)) - 1.0;
    float vf = 2.0 * st.y - 1.0;
    return vstk_finish(VSTK_CUBE_AXIS[face] + uf * VSTK_CUBE_U[face] + vf * VSTK_CUBE_V[face], true);
}
