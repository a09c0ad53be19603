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
// sampled with a trilinear mipmap filter. Its footprint: with QUAD_FOOTPRINT (the models without a
// seam or wrap inside the picture: fisheye and the other dome models) the implicit one of texture(),
// the differences of (s, t) across the pixel's 2x2 quad, one level of detail a quad as every GPU
// does; a pixel outside the picture (or the map) lends the lookup a quad-mate's (s, t) (quad_filled),
// so a lit edge pixel's footprint is that of its lit quad-mates, not a jump to (0, 0). On llvmpipe
// this is 4-5 ms of a 1280x720 frame less than textureGrad's level of detail per pixel (one-off A/B).
// Otherwise (360 models: s wraps around, u_wrap_s = 1; a cube layout's faces) textureGrad with the
// difference to the pixel's neighbour in its quad (dFdxFine / dFdyFine), none where that neighbour's
// validity differs or the difference crosses a seam (more than a quarter picture).
// With YUV_PLANES the media is a decoder's yuv420p frame as it is: an R8 Y plane and an RG8 texture of
// the U and V planes (half resolution), filtered per plane and converted after filtering, rgb = u_yuv_matrix yuv + u_yuv_offset
// (toolkit.runtime.media.yuv_to_rgb: affine, so filtering commutes with it; the sRGB decode comes
// after, as for an RGB picture).
// With COMPENSATE (and BITS) the pass is also the projector's compensation (runtime/compensate.glsl,
// the same arithmetic as compensate.frag on the colour texture this pass writes otherwise; gain at
// unit 0): it writes the two colour attachments of a CompensationPass slot (linear, signal), so the
// colour never goes through a texture.
// For a viewer that holds still the pixel's (s, t, valid) and footprint do not change from one video
// frame to the next: ST_OUTPUT writes them (RGBA32F attachments: (s, t, valid, 0), and (gx, gy) but
// with QUAD_FOOTPRINT, where (s, t) is kept as quad_filled made it) and ST_INPUT reads them back (units 5, 6) instead of decoding the
// world map and projecting: the same values, so the same bytes (tested), at a texel fetch each instead
// of ~8 ms a 1280x720 frame.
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
#ifndef QUAD_FOOTPRINT
layout(location = 1) out vec4 o_grad;
#endif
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
#ifndef QUAD_FOOTPRINT
layout(binding = 6) uniform sampler2D u_grad;
#endif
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

vec3 media_linear(vec3 c) {
    return u_srgb == 1 ? srgb_to_linear(clamp(c, 0.0, 1.0)) : c;
}

#ifdef QUAD_FOOTPRINT
// the (s, t) a pixel gives the quad's implicit footprint: its own in the picture (r.z = 1), else its
// row mate's, else its column mate's (own or row mate's, so the diagonal's last); straight-line code,
// every lane of the quad runs it (the derivatives need them all)
vec2 quad_filled(vec3 r) {
    bool x_odd = (int(gl_FragCoord.x) & 1) == 1, y_odd = (int(gl_FragCoord.y) & 1) == 1;
    vec3 dx = dFdxFine(r);
    vec3 a = r.z > 0.5 ? r : (x_odd ? r - dx : r + dx);
    vec3 dy = dFdyFine(a);
    return (a.z > 0.5 ? a : (y_odd ? a - dy : a + dy)).xy;
}

// the media's linear colour at st, trilinear with the quad's footprint (called by every lane)
vec3 media_colour(vec2 st) {
#ifdef YUV_PLANES
    vec3 c = u_yuv_matrix * vec3(texture(u_y, st).r, texture(u_uv, st).rg) + u_yuv_offset;
#else
    vec3 c = texture(u_media, st).rgb;
#endif
    return media_linear(c);
}
#else
// the media's linear colour at st, trilinear with the footprint (gx, gy) (seams and folds: none larger
// than a quarter picture)
vec3 media_colour(vec2 st, vec2 gx, vec2 gy) {
    if (length(gx) > 0.25) gx = vec2(0.0);
    if (length(gy) > 0.25) gy = vec2(0.0);
#ifdef YUV_PLANES
    vec3 c = u_yuv_matrix * vec3(textureGrad(u_y, st, gx, gy).r, textureGrad(u_uv, st, gx, gy).rg)
             + u_yuv_offset;
#else
    vec3 c = textureGrad(u_media, st, gx, gy).rgb;
#endif
    return media_linear(c);
}
#endif

void main() {
    ivec2 q = ivec2(gl_FragCoord.xy);
    vec2 gx = vec2(0.0), gy = vec2(0.0);
#ifdef ST_INPUT
    vec3 r = texelFetch(u_st, q, 0).xyz;
#ifndef QUAD_FOOTPRINT
    vec4 g = texelFetch(u_grad, q, 0);
    gx = g.xy;
    gy = g.zw;
#endif
#else
    vec3 r = st_of_pixel(q);
#ifndef QUAD_FOOTPRINT
    vec3 dx = dFdxFine(r), dy = dFdyFine(r);
    gx = dx.z == 0.0 ? wrap(dx.xy) : vec2(0.0);
    gy = dy.z == 0.0 ? wrap(dy.xy) : vec2(0.0);
#endif
#endif
#ifdef QUAD_FOOTPRINT
#ifndef ST_INPUT
    r.xy = quad_filled(r);  // kept filled by ST_OUTPUT: a still viewer's frames skip it
#endif
#endif
#ifdef ST_OUTPUT
    o_st = vec4(r, 0.0);
#ifndef QUAD_FOOTPRINT
    o_grad = vec4(gx, gy);
#endif
#else
#ifdef QUAD_FOOTPRINT
    vec3 c = media_colour(r.xy);
#else
    vec3 c = media_colour(r.xy, gx, gy);
#endif
    vec4 o = r.z > 0.5 ? vec4(c, 1.0) : vec4(0.0);
#ifdef COMPENSATE
    vstk_compensate(o, texelFetch(t_gain, q, 0).x, uvec2(q), o_linear, o_signal);
#else
    o_out = o;
#endif
#endif
}
