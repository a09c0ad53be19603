#version 430
// 2D media through a viewer map: each projector pixel samples the picture by its viewing direction.
// Twin: toolkit.runtime.media.sample_media_reference (numpy, level 0, bilinear). One fragment pass over
// the projector's lit tiles (maps/viewer_spans.vert; fragment (x, y) = pixel (x, y), row 0 = the
// picture's top) into one RGBA32F colour attachment: rgb = the media colour (sRGB decoded to linear
// when u_srgb = 1), a = validity. (Texel fetches and fragment writes: llvmpipe runs the image loads and
// stores of a compute pass several times slower.)
// The pixel's direction is either read (u_dirs: RGBA32F, xyz = world direction, a = validity) or,
// with WORLD_INPUT, formed here from the baked world-position map (u_world: the packed RGBA32UI input
// of toolkit/maps/gl_pass.py pack_viewer_input, positions relative to the venue origin) and the eye
// (u_eye, relative to the same origin): normalize(S - O), the twin of
// toolkit.raster.map_input.WorldMap.directions. The model projects it to (s, t); the picture is
// sampled with textureGrad, the footprint for the mipmap filter being the difference to the pixel's
// neighbour in its 2x2 quad (dFdxFine / dFdyFine), none where that neighbour's validity differs or the
// difference crosses a seam (more than a quarter picture); s wraps around for 360 models (u_wrap_s = 1).
// With YUV_PLANES the media is a decoder's yuv420p frame as it is: an R8 Y plane and an RG8 texture of
// the U and V planes (half resolution), filtered per plane and converted after filtering, rgb = u_yuv_matrix yuv + u_yuv_offset
// (toolkit.runtime.media.yuv_to_rgb: affine, so filtering commutes with it; the sRGB decode comes
// after, as for an RGB picture).
// With COMPENSATE (and BITS) the pass is also the projector's compensation (runtime/compensate.glsl,
// the same arithmetic as compensate.frag on the colour texture this pass writes otherwise; gain at
// unit 0): it writes the two colour attachments of a CompensationPass slot (linear, signal), so the
// colour never goes through a texture.
// For a viewer that holds still the pixel's (s, t, valid) and footprint do not change from one video
// frame to the next: ST_OUTPUT writes them (two RGBA32F attachments: (s, t, valid, 0), (gx, gy)) and
// ST_INPUT reads them back (units 5, 6) instead of decoding the world map and projecting: the same
// values, so the same bytes (tested), at a texel fetch each instead of ~8 ms a 1280x720 frame.
#extension GL_ARB_derivative_control : require
#include "projection/models.glsl"
#include "maps/viewer.glsl"

#ifdef VSTK_MODEL
const int u_model = VSTK_MODEL;
const vec4 u_p[4] = VSTK_PARAMS;
#else
uniform int u_model;
uniform vec4 u_p[4];
#endif

#if defined(ST_OUTPUT)
layout(location = 0) out vec4 o_st;
layout(location = 1) out vec4 o_grad;
#elif defined(COMPENSATE)
#include "runtime/compensate.glsl"
layout(binding = 0) uniform sampler2D t_gain;
#ifdef SIGNAL_ONLY
vec4 o_linear;
layout(location = 0) out vec4 o_signal;
#else
layout(location = 0) out vec4 o_linear;
layout(location = 1) out vec4 o_signal;
#endif
#else
layout(location = 0) out vec4 o_out;
#endif
#ifdef ST_INPUT
layout(binding = 5) uniform sampler2D u_st;
layout(binding = 6) uniform sampler2D u_grad;
#endif

#ifdef WORLD_INPUT
layout(binding = 2) uniform usampler2D u_world;
uniform vec3 u_eye;
uniform bool u_use_normal;
#else
layout(binding = 2) uniform sampler2D u_dirs;
#endif
uniform mat3 u_media_from_world;

// (s, t, valid) of pixel q: its direction through the media's model
vec3 st_of_pixel(ivec2 q) {
#ifdef WORLD_INPUT
    vec4 d = vstk_viewer_dir_packed(texelFetch(u_world, q, 0), u_eye, u_use_normal);
#else
    vec4 d = texelFetch(u_dirs, q, 0);
#endif
    vec3 r = vec3(0.0);
    if (d.a > 0.5) {
        vec4 p[4] = u_p;
        r = vstk_project(u_model, u_media_from_world * d.xyz, p);
    }
    return r;
}

#ifdef YUV_PLANES
layout(binding = 3) uniform sampler2D u_y;
layout(binding = 4) uniform sampler2D u_uv;  // RG: U, V at half resolution
uniform mat3 u_yuv_matrix;
uniform vec3 u_yuv_offset;
#else
layout(binding = 3) uniform sampler2D u_media;
#endif
uniform int u_wrap_s;
uniform int u_srgb;

vec2 wrap(vec2 g) {
    if (u_wrap_s == 1) g.x -= round(g.x);
    return g;
}

vec3 srgb_to_linear(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), step(vec3(0.04045), c));
}

// the media's linear colour at st, trilinear with the footprint (gx, gy) (seams and folds: none larger
// than a quarter picture)
vec3 media_colour(vec2 st, vec2 gx, vec2 gy) {
    if (length(gx) > 0.25) gx = vec2(0.0);
    if (length(gy) > 0.25) gy = vec2(0.0);
#ifdef YUV_PLANES
    vec3 yuv = vec3(textureGrad(u_y, st, gx, gy).r, textureGrad(u_uv, st, gx, gy).rg);
    vec3 c = u_yuv_matrix * yuv + u_yuv_offset;
#else
    vec3 c = textureGrad(u_media, st, gx, gy).rgb;
#endif
    if (u_srgb == 1) c = srgb_to_linear(clamp(c, 0.0, 1.0));
    return c;
}

void main() {
    ivec2 q = ivec2(gl_FragCoord.xy);
#ifdef ST_INPUT
    vec3 r = texelFetch(u_st, q, 0).xyz;
    vec4 g = texelFetch(u_grad, q, 0);
    vec2 gx = g.xy, gy = g.zw;
#else
    vec3 r = st_of_pixel(q);
    vec3 dx = dFdxFine(r), dy = dFdyFine(r);
    vec2 gx = dx.z == 0.0 ? wrap(dx.xy) : vec2(0.0);
    vec2 gy = dy.z == 0.0 ? wrap(dy.xy) : vec2(0.0);
#endif
#ifdef ST_OUTPUT
    o_st = vec4(r, 0.0);
    o_grad = vec4(gx, gy);
#else
    vec4 o = r.z > 0.5 ? vec4(media_colour(r.xy, gx, gy), 1.0) : vec4(0.0);
#ifdef COMPENSATE
    vstk_compensate(o, texelFetch(t_gain, q, 0).x, uvec2(q), o_linear, o_signal);
#else
    o_out = o;
#endif
#endif
}
