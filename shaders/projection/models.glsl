// Dispatch on the model id of toolkit/projection/gl.py (MODEL_IDS).
#include "projection/universal.glsl"
#include "projection/sphere360.glsl"
#include "projection/dome.glsl"
#include "projection/screens.glsl"
#include "projection/lenses.glsl"
#include "projection/camera.glsl"

// st: picture coordinates in double (exact pixel centres; the rims of hemispherical lenses amplify
// the rounding of a float st past the 2e-6 rad budget)
vec4 vstk_unproject(int model, dvec2 st, vec4 p[4]) {
    switch (model) {
    case 1: return vstk_universal_unproject(st, p);
    case 2: return vstk_panorama_unproject(st, p);
    case 3: return vstk_dome_unproject(st, p);
    case 4: return vstk_equirect_unproject(st, p);
    case 5: return vstk_cubemap_unproject(st, p);
    case 6: return vstk_nscreen_unproject(st, p);
    case 7: return vstk_vr_unproject(st, p);
    case 8: return vstk_spherelens_unproject(st, p);
    case 9: return vstk_ellipsoid_unproject(st, p);
    case 10: return vstk_oblique_unproject(st, p);
    case 11: return vstk_offaxis_unproject(st, p);
    case 12: return vstk_pinhole_unproject(st, p, 0);
    case 13: return vstk_pinhole_unproject(st, p, 1);
    case 14: return vstk_fisheye_camera_unproject(st, p);
    }
    return vec4(0.0);
}

// direction (any length) -> (st, valid) (twin: PerspectiveModel.project)
vec3 vstk_project(int model, vec3 v, vec4 p[4]) {
    float n = length(v);
    if (!(n > 0.0) || isinf(n)) return vec3(0.0);
    v /= n;
    switch (model) {
    case 1: return vstk_universal_project(v, p);
    case 2: return vstk_panorama_project(v, p);
    case 3: return vstk_dome_project(v, p);
    case 4: return vstk_equirect_project(v, p);
    case 5: return vstk_cubemap_project(v, p);
    case 6: return vstk_nscreen_project(v, p);
    case 7: return vstk_vr_project(v, p);
    case 8: return vstk_spherelens_project(v, p);
    case 9: return vstk_ellipsoid_project(v, p);
    case 10: return vstk_oblique_project(v, p);
    case 11: return vstk_offaxis_project(v, p);
    case 12: return vstk_pinhole_project(v, p, 0);
    case 13: return vstk_pinhole_project(v, p, 1);
    case 14: return vstk_fisheye_camera_project(v, p);
    }
    return vec3(0.0);
}
