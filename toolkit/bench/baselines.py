"""The classic methods the visual-sphere rasterizer is measured against.

* :class:`CubeFaceBaseline`: render the six 90-degree faces of a cube around the eye with ordinary GL
  rasterization (optionally MSAA), then resample the cube through the perspective map (bilinear).
  What dome tools do today.
* :func:`raycast_render`: Open3D (Embree) ray casting with ``spp`` jittered-grid samples per pixel; at
  16 x 16 samples it is the benchmark's ground truth.

Scenes here are plain arrays: ``vertices (n, 3) float64`` in world metres, ``faces (m, 3) int``,
``colors (n, 3) float`` in [0, 1] (vertex colours, interpolated); the eye is subtracted in float64.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class Frame:
    """A rendered perspective-map frame: colour ``(H, W, 3)``, coverage ``(H, W)``, distance depth ``(H, W)``."""

    color: np.ndarray
    coverage: np.ndarray
    depth: np.ndarray


def faces_drawn(vertices: np.ndarray, faces: np.ndarray, eye) -> np.ndarray:
    """The faces the sphere rasterizer draws by default (``cull_back="auto"``): the front faces of the
    closed parts whose back faces :func:`toolkit.raster.topology.auto_cull` culls, every face of the
    rest. The GL baselines draw the same set, so that no method is spared the back faces another draws
    (GL's own face culling would drop the same faces)."""
    from toolkit.raster.topology import _dets, auto_cull

    faces = np.asarray(faces)
    m = auto_cull(faces, vertices, eye)
    if m is False:
        return faces
    rel = np.asarray(vertices, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
    det = _dets(rel[faces[:, 0]], rel[faces[:, 1]], rel[faces[:, 2]])
    return faces[(det <= 0) | ~np.asarray(m, dtype=bool)]  # normals (B - A) x (C - A) towards the eye


def subpixel_offsets(n: int) -> np.ndarray:
    """Centres of an ``n x n`` grid inside a pixel, as offsets in pixels from the pixel centre: ``(n*n, 2)``."""
    g = (np.arange(n) + 0.5) / n - 0.5
    sx, sy = np.meshgrid(g, g)
    return np.stack([sx.ravel(), sy.ravel()], axis=-1)


def interpolate_map(dirs: np.ndarray, valid: np.ndarray, offsets_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Directions at sub-pixel positions by bilinear interpolation of a map (then renormalized).

    Used for maps without an analytic model (baked maps). ``offsets_px (k, 2)``: (dx, dy) in pixels.
    Returns ``dirs (H, W, k, 3)`` and ``valid (H, W, k)`` (a sample is valid when its 4 neighbours are).
    """
    h, w = valid.shape
    ys, xs = np.mgrid[0:h, 0:w]
    return interpolate_map_at(dirs, valid, ys, xs, offsets_px)


def interpolate_map_at(dirs: np.ndarray, valid: np.ndarray, ys: np.ndarray, xs: np.ndarray,
                       offsets_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`interpolate_map` for the pixels ``(ys, xs)`` only (any equal shapes ``S``).

    Returns ``dirs S + (k, 3)`` and ``valid S + (k,)``; the same values as the full map's at those pixels.
    """
    from toolkit.raster.map_input import interpolate_dirs

    ys = np.asarray(ys)
    xs = np.asarray(xs)
    off = np.asarray(offsets_px, dtype=np.float64)
    d, ok = interpolate_dirs(dirs, valid, xs[..., None] + off[:, 0], ys[..., None] + off[:, 1])
    return d, ok & valid[ys, xs][..., None]


def raycast_render(
    vertices: np.ndarray,
    faces: np.ndarray,
    colors: np.ndarray,
    sample_dirs: np.ndarray,
    sample_valid: np.ndarray,
    eye: np.ndarray,
) -> Frame:
    """Ray cast ``k`` samples per pixel with Open3D and box-filter them.

    Parameters
    ----------
    sample_dirs : (H, W, k, 3) float64
        Unit directions of the samples of each pixel (world frame, from ``eye``).
    sample_valid : (H, W, k) bool
    Returns
    -------
    Frame
        Coverage = fraction of valid samples that hit; colour = mean colour of those samples (premultiplied
        by coverage, i.e. over a black background); depth = mean hit distance of the hitting samples.
    """
    import open3d as o3d

    eye = np.asarray(eye, dtype=np.float64)
    verts_rel = (np.asarray(vertices, dtype=np.float64) - eye).astype(np.float32)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(verts_rel), o3d.core.Tensor(np.asarray(faces, dtype=np.uint32)))
    h, w, k, _ = sample_dirs.shape
    # the three vertex colours of every face, gathered once per hit ray
    face_col = np.asarray(colors, dtype=np.float32)[np.asarray(faces, dtype=np.int64)]
    color = np.zeros((h * w, 3))
    coverage = np.zeros(h * w)
    depth = np.zeros(h * w)
    flat_dirs = sample_dirs.reshape(h * w, k, 3)
    flat_valid = sample_valid.reshape(h * w, k)
    # pixels in chunks of about RAY_CHUNK rays, and the shading only of the rays that hit: whole-frame
    # float64 temporaries (16 spp at 1280x720: 15M rays, several 350 MB arrays) cost 10-17 s of page
    # faults a frame against 1.6 s of ray casting
    step = max(1, RAY_CHUNK // k)
    for a in range(0, h * w, step):
        d = flat_dirs[a:a + step].reshape(-1, 3).astype(np.float32)
        rays = np.concatenate([np.zeros_like(d), d], axis=1)
        res = scene.cast_rays(o3d.core.Tensor(rays), nthreads=0)
        t = res["t_hit"].numpy()
        ok = flat_valid[a:a + step]
        n = len(ok)
        hi = np.flatnonzero(np.isfinite(t) & ok.reshape(-1))
        pix = hi // k
        uv = res["primitive_uvs"].numpy()[hi]
        # Open3D's primitive_uvs (u, v) weight vertices 1 and 2; vertex 0 gets 1 - u - v.
        wts = np.concatenate([1.0 - uv.sum(axis=1, keepdims=True), uv], axis=1)
        col = np.einsum("rvc,rv->rc", face_col[res["primitive_ids"].numpy()[hi]], wts)
        nvalid = np.maximum(ok.sum(axis=-1), 1)
        nhit = np.bincount(pix, minlength=n)
        pixel_valid = ok.any(axis=-1)
        coverage[a:a + n] = np.where(pixel_valid, nhit / nvalid, 0.0)
        for ch in range(3):
            color[a:a + n, ch] = np.where(pixel_valid, np.bincount(pix, weights=col[:, ch], minlength=n) / nvalid, 0.0)
        tsum = np.bincount(pix, weights=t[hi], minlength=n)
        depth[a:a + n] = np.where(pixel_valid & (nhit > 0), tsum / np.maximum(nhit, 1), 0.0)
    return Frame(color=color.reshape(h, w, 3), coverage=coverage.reshape(h, w), depth=depth.reshape(h, w))


RAY_CHUNK = 1 << 20  # rays cast and reduced per chunk by raycast_render


# Cube faces in the order of ffmpeg's c6x1 layout (right, left, up, down, front, back), each as the
# rotation camera_from_world whose rows are the face camera's +X, +Y (down), +Z (forward) in the map frame.
_FACE_AXES = (
    ((0, 0, -1), (0, 1, 0), (1, 0, 0)),    # +X
    ((0, 0, 1), (0, 1, 0), (-1, 0, 0)),    # -X
    ((1, 0, 0), (0, 0, 1), (0, -1, 0)),    # -Y (up in the OpenCV frame)
    ((1, 0, 0), (0, 0, -1), (0, 1, 0)),    # +Y (down)
    ((1, 0, 0), (0, 1, 0), (0, 0, 1)),     # +Z
    ((-1, 0, 0), (0, 1, 0), (0, 0, -1)),   # -Z
)

_VERT = """
#version 430
uniform mat3 face_from_map;
uniform float near;
uniform float far;
uniform vec2 scale = vec2(1.0);  // NDC per unit of x/z, y/z (1: the 90-degree cube face)
in vec3 in_pos;      // relative to the eye, map frame
in vec3 in_color;
out vec3 v_color;
out vec3 v_pos;
void main() {
    vec3 p = face_from_map * in_pos;
    v_color = in_color;
    v_pos = in_pos;  // interpolated (perspective-correct), its length taken per fragment
    // 90-degree square frustum looking down +Z. y is not flipped: framebuffer row 0 (read first) is
    // p.y/p.z = -1, which is texture row t = 0 in the resample lookup below.
    float a = (far + near) / (far - near);
    float b = -2.0 * far * near / (far - near);
    gl_Position = vec4(p.x * scale.x, p.y * scale.y, a * p.z + b, p.z);
}
"""

_FRAG = """
#version 430
in vec3 v_color;
in vec3 v_pos;
layout(location = 0) out vec4 out_color;
layout(location = 1) out vec4 out_depth;
void main() {
    out_color = vec4(v_color, 1.0);
    out_depth = vec4(length(v_pos), 0.0, 0.0, 1.0);
}
"""

_RESAMPLE = """
#version 430
layout(local_size_x = 16, local_size_y = 16) in;
uniform sampler2DArray faces_color;
uniform sampler2DArray faces_depth;
uniform int width;
uniform int height;
uniform mat3 face_from_map[6];
layout(std430, binding = 0) readonly buffer Dirs { vec4 dirs[]; };     // xyz dir, w valid
layout(std430, binding = 1) writeonly buffer Out { vec4 outc[]; };     // rgb, coverage
layout(std430, binding = 2) writeonly buffer OutZ { float outz[]; };
void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= width || px.y >= height) return;
    int i = px.y * width + px.x;
    vec4 d = dirs[i];
    if (d.w < 0.5) { outc[i] = vec4(0.0); outz[i] = 0.0; return; }
    vec3 a = abs(d.xyz);
    int f;
    if (a.x >= a.y && a.x >= a.z) f = d.x > 0.0 ? 0 : 1;
    else if (a.y >= a.z) f = d.y < 0.0 ? 2 : 3;
    else f = d.z > 0.0 ? 4 : 5;
    vec3 p = face_from_map[f] * d.xyz;
    vec2 uv = vec2(p.x / p.z, p.y / p.z) * 0.5 + 0.5;
    vec4 c = texture(faces_color, vec3(uv, float(f)));
    vec4 z = texture(faces_depth, vec3(uv, float(f)));
    outc[i] = c;
    outz[i] = z.a > 0.0 ? z.r : 0.0;
}
"""


# Sphere sprites (particles) for the GL baselines: one point per particle, a geometry shader emits a
# conservative quad around the sphere's projection and the fragment shader intersects the pixel's ray with
# the sphere (exact silhouette, the hit distance as depth), as a game engine draws sphere impostors.
_SPRITE_VERT = """
#version 430
uniform mat3 face_from_map;
in vec3 in_pos;      // centre relative to the eye, map frame
in float in_radius;
in vec3 in_color;
out vec4 g_sphere;   // centre in the view frame, radius
out vec3 g_color;
void main() {
    g_sphere = vec4(face_from_map * in_pos, in_radius);
    g_color = in_color;
    gl_Position = vec4(0.0, 0.0, 0.0, 1.0);
}
"""

_SPRITE_GEOM = """
#version 430
layout(points) in;
layout(triangle_strip, max_vertices = 4) out;
uniform vec2 scale;  // NDC per unit of x/z and y/z
in vec4 g_sphere[];
in vec3 g_color[];
out vec2 f_xy;       // x/z, y/z of the view ray
flat out vec4 f_sphere;
flat out vec3 f_color;
float lo_of(float c, float z, float r) { float a = c - r; return a / (a < 0.0 ? z - r : z + r); }
float hi_of(float c, float z, float r) { float a = c + r; return a / (a > 0.0 ? z - r : z + r); }
void main() {
    vec4 s = g_sphere[0];
    if (s.z <= s.w * 1.01) return;  // reaches behind the view plane: outside a 90-degree view
    vec2 lo = vec2(lo_of(s.x, s.z, s.w), lo_of(s.y, s.z, s.w));
    vec2 hi = vec2(hi_of(s.x, s.z, s.w), hi_of(s.y, s.z, s.w));
    if (any(greaterThan(lo * scale, vec2(1.0))) || any(lessThan(hi * scale, vec2(-1.0)))) return;
    for (int k = 0; k < 4; ++k) {
        vec2 xy = vec2((k & 1) != 0 ? hi.x : lo.x, (k & 2) != 0 ? hi.y : lo.y);
        f_xy = xy; f_sphere = s; f_color = g_color[0];
        gl_Position = vec4(xy * scale, 0.0, 1.0);
        EmitVertex();
    }
    EndPrimitive();
}
"""

_SPRITE_FRAG = """
#version 430
uniform float near;
uniform float far;
in vec2 f_xy;
flat in vec4 f_sphere;
flat in vec3 f_color;
layout(location = 0) out vec4 out_color;
layout(location = 1) out vec4 out_depth;
void main() {
    vec3 d = normalize(vec3(f_xy, 1.0));
    float b = dot(d, f_sphere.xyz);
    float disc = b * b - (dot(f_sphere.xyz, f_sphere.xyz) - f_sphere.w * f_sphere.w);
    if (disc < 0.0) discard;
    float t = b - sqrt(disc);
    float z = t * d.z;
    float a = (far + near) / (far - near), bb = -2.0 * far * near / (far - near);
    gl_FragDepth = 0.5 * (a + bb / z) + 0.5;
    out_color = vec4(f_color, 1.0);
    out_depth = vec4(t, 0.0, 0.0, 1.0);
}
"""


class _GLContent:
    """Triangles (vertex colours) and sphere sprites uploaded for the GL baselines; ``draw(face_from_map, scale)``
    draws them into the bound framebuffer with the depth test (a 90-degree frustum along the view's +Z,
    ``scale`` NDC per unit of x/z, y/z)."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.prog = ctx.program(vertex_shader=_VERT, fragment_shader=_FRAG)
        self.sprite = ctx.program(vertex_shader=_SPRITE_VERT, geometry_shader=_SPRITE_GEOM,
                                  fragment_shader=_SPRITE_FRAG)
        self.vao = self.svao = None
        self._bufs = []

    def set_scene(self, vertices, faces, colors, eye, sprites=None) -> None:
        """Upload triangles (eye subtracted in float64 before the float32 upload) and optional sprites
        ``(centers (p, 3), radii (p,), colors (p, 3))`` in world metres."""
        for b in self._bufs:
            b.release()
        self._bufs = []
        eye = np.asarray(eye, dtype=np.float64)
        radius = [np.zeros(1)]
        self.vao = self.svao = None
        if len(faces):
            rel = (np.asarray(vertices, dtype=np.float64) - eye).astype(np.float32)
            data = np.concatenate([rel, np.asarray(colors, dtype=np.float32)], axis=1)
            vbo, ibo = self.ctx.buffer(data.tobytes()), self.ctx.buffer(np.asarray(faces, dtype=np.uint32).tobytes())
            self._bufs += [vbo, ibo]
            self.vao = self.ctx.vertex_array(self.prog, [(vbo, "3f 3f", "in_pos", "in_color")], ibo)
            radius.append(np.linalg.norm(rel, axis=1))
        if sprites is not None and len(sprites[0]):
            c, r, col = sprites
            rel = (np.asarray(c, dtype=np.float64) - eye)
            data = np.concatenate([rel, np.asarray(r, dtype=np.float64)[:, None],
                                   np.asarray(col, dtype=np.float64)], axis=1).astype(np.float32)
            sbo = self.ctx.buffer(data.tobytes())
            self._bufs.append(sbo)
            self.svao = self.ctx.vertex_array(self.sprite, [(sbo, "3f 1f 3f", "in_pos", "in_radius", "in_color")])
            dist = np.linalg.norm(rel, axis=1)
            radius += [dist - r, dist + r]
        radius = np.concatenate(radius)
        near = float(max(1e-3, radius[radius > 0].min() * 0.5 if (radius > 0).any() else 1e-3))
        far = float(radius.max() * 2.0 + 1.0)
        for p in (self.prog, self.sprite):
            p["near"].value, p["far"].value = near, far

    def draw(self, face_from_map: np.ndarray, scale=(1.0, 1.0)) -> None:
        import moderngl

        m = np.asarray(face_from_map, dtype=np.float32).T.copy().tobytes()
        if self.vao is not None:
            self.prog["face_from_map"].write(m)
            if "scale" in self.prog:
                self.prog["scale"].value = tuple(scale)
            self.vao.render()
        if self.svao is not None:
            self.sprite["face_from_map"].write(m)
            self.sprite["scale"].value = tuple(float(s) for s in scale)
            self.svao.render(moderngl.POINTS)

    def release(self) -> None:
        for b in self._bufs:
            b.release()
        self._bufs = []
        self.prog.release()
        self.sprite.release()


class RectilinearView:
    """One ordinary rectilinear view through GL's own rasterizer, ``size`` pixels, ``fov_deg`` horizontal,
    looking along the map frame's +Z, with the colour and the distance read back: the floor a sphere
    rasterizer is compared with (one view of the content, no resampling)."""

    def __init__(self, ctx, size, fov_deg: float = 90.0, samples: int = 0):
        self.ctx = ctx
        self.width, self.height = size
        self.content = _GLContent(ctx)
        sx = 1.0 / np.tan(np.radians(fov_deg) / 2)
        self.scale = (sx, sx * self.width / self.height)
        self.fbo = ctx.framebuffer(
            color_attachments=[ctx.renderbuffer(size, 4, samples=samples, dtype="f1"),
                               ctx.renderbuffer(size, 4, samples=samples, dtype="f4")],
            depth_attachment=ctx.depth_renderbuffer(size, samples=samples))
        self._c = ctx.buffer(reserve=self.width * self.height * 4)
        self._z = ctx.buffer(reserve=self.width * self.height * 16)

    def set_scene(self, vertices, faces, colors, eye, sprites=None) -> None:
        self.content.set_scene(vertices, faces, colors, eye, sprites)

    def render(self) -> Frame:
        import moderngl

        from toolkit.gl.context import bound_framebuffer

        ctx = self.ctx
        previous = bound_framebuffer(ctx)
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST)
        self.fbo.use()
        self.fbo.clear(0, 0, 0, 0, depth=1.0)
        self.content.draw(np.eye(3), self.scale)
        ctx.disable(moderngl.DEPTH_TEST)
        previous.use()  # never leave this view's framebuffer bound: it is released with the view
        self.fbo.read_into(self._c, components=4, attachment=0, dtype="f1")
        self.fbo.read_into(self._z, components=4, attachment=1, dtype="f4")
        c = np.frombuffer(self._c.read(), dtype=np.uint8).reshape(self.height, self.width, 4)
        z = np.frombuffer(self._z.read(), dtype=np.float32).reshape(self.height, self.width, 4)
        return Frame(color=c[..., :3], coverage=c[..., 3], depth=z[..., 0])

    def release(self) -> None:
        self.content.release()
        self.fbo.release()


class CubeFaceBaseline:
    """Render six cube faces with ordinary rasterization (± MSAA), then resample through a map.

    Parameters
    ----------
    ctx : moderngl.Context
    face_size : int
        Pixels per cube face edge (512, 1024, 2048).
    samples : int
        MSAA samples (0 = none).
    dirs, valid : (H, W, 3), (H, W)
        The perspective map the cube is resampled into (map frame = the scene frame around the eye).
    """

    def __init__(self, ctx, face_size: int, samples: int, dirs: np.ndarray, valid: np.ndarray):
        self.ctx = ctx
        self.face_size = face_size
        self.samples = samples
        self.height, self.width = valid.shape
        self.content = _GLContent(ctx)
        self.resample = ctx.compute_shader(_RESAMPLE)
        n = face_size
        self.tex_color = ctx.texture_array((n, n, 6), 4, dtype="f1")
        self.tex_depth = ctx.texture_array((n, n, 6), 4, dtype="f4")
        # colour (and coverage) bilinear, as dome tools resample; depth nearest: a bilinear mix of two
        # surfaces at an occlusion boundary is a distance neither has (0.27 m mean error here)
        self.tex_color.filter = (0x2601, 0x2601)  # GL_LINEAR
        self.tex_depth.filter = (0x2600, 0x2600)  # GL_NEAREST
        for t in (self.tex_color, self.tex_depth):
            t.repeat_x = t.repeat_y = False
        self.fbo_ms = ctx.framebuffer(
            color_attachments=[
                ctx.renderbuffer((n, n), 4, samples=samples, dtype="f1"),
                ctx.renderbuffer((n, n), 4, samples=samples, dtype="f4"),
            ],
            depth_attachment=ctx.depth_renderbuffer((n, n), samples=samples),
        )
        self.fbo_resolve = ctx.framebuffer(
            color_attachments=[ctx.renderbuffer((n, n), 4, dtype="f1"), ctx.renderbuffer((n, n), 4, dtype="f4")]
        )
        self._sc = ctx.buffer(reserve=n * n * 4)
        self._sd = ctx.buffer(reserve=n * n * 16)
        packed = np.zeros((self.height * self.width, 4), dtype=np.float32)
        packed[:, :3] = dirs.reshape(-1, 3)
        packed[:, 3] = valid.reshape(-1)
        self.buf_dirs = ctx.buffer(packed.tobytes())
        self.buf_out = ctx.buffer(reserve=self.height * self.width * 16)
        self.buf_z = ctx.buffer(reserve=self.height * self.width * 4)

    def set_scene(self, vertices: np.ndarray, faces: np.ndarray, colors: np.ndarray, eye: np.ndarray,
                  sprites=None) -> None:
        """Upload a scene (eye subtracted in float64 before the float32 upload); ``sprites``: optional
        sphere sprites ``(centers (p, 3), radii (p,), colors (p, 3))``, world metres."""
        self.content.set_scene(vertices, faces, colors, eye, sprites)

    def render(self) -> None:
        """Render the six faces and resample them into the map (results stay on the GPU)."""
        ctx = self.ctx
        n = self.face_size
        import moderngl

        from toolkit.gl.context import bound_framebuffer

        previous = bound_framebuffer(ctx)
        # moderngl's enable() takes its own flags, not GL enums (0x0B71 enabled BLEND and no depth test)
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST)
        for f, axes in enumerate(_FACE_AXES):
            self.fbo_ms.use()
            self.fbo_ms.clear(0, 0, 0, 0, depth=1.0)
            self.content.draw(axes)
            # MSAA resolve (and, for both, a copy into layer f of the face arrays)
            ctx.copy_framebuffer(self.fbo_resolve, self.fbo_ms)
            self.fbo_resolve.read_into(self._sc, viewport=(0, 0, n, n), components=4, attachment=0, dtype="f1")
            self.tex_color.write(self._sc, viewport=(0, 0, f, n, n, 1))
            self.fbo_resolve.read_into(self._sd, viewport=(0, 0, n, n), components=4, attachment=1, dtype="f4")
            self.tex_depth.write(self._sd, viewport=(0, 0, f, n, n, 1))
        ctx.disable(moderngl.DEPTH_TEST)
        previous.use()  # never leave the face framebuffers bound: they are released with the baseline
        self.tex_color.use(0)
        self.tex_depth.use(1)
        self.resample["faces_color"].value = 0
        self.resample["faces_depth"].value = 1
        self.resample["width"].value = self.width
        self.resample["height"].value = self.height
        mats = np.stack([np.asarray(a, dtype=np.float32) for a in _FACE_AXES])
        self.resample["face_from_map"].write(np.ascontiguousarray(mats.transpose(0, 2, 1)).tobytes())
        self.buf_dirs.bind_to_storage_buffer(0)
        self.buf_out.bind_to_storage_buffer(1)
        self.buf_z.bind_to_storage_buffer(2)
        self.resample.run((self.width + 15) // 16, (self.height + 15) // 16)

    def read(self) -> Frame:
        """Download the resampled frame (float32 views of the downloads, as the sphere rasterizer's)."""
        c = np.frombuffer(self.buf_out.read(), dtype=np.float32).reshape(self.height, self.width, 4)
        z = np.frombuffer(self.buf_z.read(), dtype=np.float32).reshape(self.height, self.width)
        return Frame(color=c[..., :3], coverage=c[..., 3], depth=z)
