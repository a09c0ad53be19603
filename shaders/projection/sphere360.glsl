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

// direction -> picture (twins: CurvedPanorama.project, Equirectangular.project, CubeMap.project); v unit
vec3 vstk_panorama_project(vec3 v, vec4 p[4]) {
    float rho = length(v.xz);
    vec2 st = vec2(vstk_atan2(v.x, v.z) / p[0].x + 0.5, v.y / max(rho, 1e-30) / p[0].y + 0.5);
    return vstk_inside(st, rho > 0.0);
}

vec3 vstk_equirect_project(vec3 v, vec4 p[4]) {
    float rho = length(v.xz);
    float lam = rho > 1e-7 ? vstk_atan2(v.x, v.z) : 0.0;  // the poles: any longitude, take 0
    float phi = vstk_atan2(rho, -v.y);
    return vstk_inside(vec2(lam / p[0].x + 0.5, (phi - 0.5 * VSTK_PI) / p[0].y + 0.5), true);
}

// p[2].xyzw, p[3].xy = the slot of each face r, l, u, d, f, b
vec3 vstk_cubemap_project(vec3 v, vec4 p[4]) {
    vec3 a = abs(v);
    int face;
    if (a.x >= a.y && a.x >= a.z) face = v.x > 0.0 ? 0 : 1;
    else if (a.y >= a.z) face = v.y > 0.0 ? 3 : 2;
    else face = v.z > 0.0 ? 4 : 5;
    float slots[6] = float[6](p[2].x, p[2].y, p[2].z, p[2].w, p[3].x, p[3].y);
    float slot = slots[face];
    float den = dot(v, VSTK_CUBE_AXIS[face]);
    float uf = dot(v, VSTK_CUBE_U[face]) / den;
    float vf = dot(v, VSTK_CUBE_V[face]) / den;
    // a face owns its right edge: stay just inside the slot
    float s = min((slot + 0.5 * (uf + 1.0)) / 6.0, (slot + 1.0) / 6.0 - 1e-7);
    return vstk_inside(vec2(s, 0.5 * (vf + 1.0)), den > 0.0);
}
