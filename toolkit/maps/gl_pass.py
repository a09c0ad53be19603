"""GPU viewer map + brightness: one full-screen pass per projector per viewer move.

:class:`ViewerMapPass` uploads a projector's baked passes once (world position, normals, path
length, incidence cosine) and ``update(eye)`` recomputes, on the GPU, the perspective map
``normalize(S - O) W'`` (eq. 34a) and the brightness mask (eq. 34b) into two float textures that
the rasterizer can sample directly (``map_texture``: RGBA32F = v.xyz, valid; ``brightness_texture``:
R32F). The numpy references are :func:`toolkit.maps.viewer.viewer_map` / ``brightness_mask``.
The GL context is passed in; nothing here holds one.
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError
from toolkit.gl import load_shader, shader_source
from toolkit.maps.viewer import MIN_COS, _eye, brightness_mask

#: ``fragment``: one full-screen triangle into two render targets (the default; llvmpipe runs it
#: faster); ``compute``: one compute dispatch writing two images.
MODES = ("fragment", "compute")
LOCAL_SIZE = (64, 1)  # fastest of 16x16, 8x8, 32x4, 64x1, 128x1 on llvmpipe


class ViewerMapPass:
    """Viewer map and brightness of one projector on the GPU.

    Parameters
    ----------
    ctx : moderngl.Context (GL 4.3+)
    world_position : (H, W, 3) float
    valid : (H, W) bool
    normals : (H, W, 3) float, optional -- mask points whose lit side faces away from the eye
    path_length : (H, W) float metres, optional -- needed for ``inverse_square``
    cos_incidence : (H, W) float, optional -- include the incidence term
    inverse_square : bool; vignetting : float in [0, 1]; principal_point : (cx, cy) pixels
    rotation : (3, 3) float, optional -- W' of eq. 34a
    mode : "fragment" (default) | "compute" -- see :data:`MODES`; both give the same result
    q_max : float, optional -- the brightness normalizer; default: this projector's own maximum. A
        multi-projector venue passes the common one (``q_common * lumens`` of ``compute_maps``) so
        all projectors are compensated to the same level.

    ``update`` recomputes both outputs; the brightness does not depend on the eye (its
    values never change between updates), so a caller may read it once.
    """

    def __init__(self, ctx, world_position, valid, *, normals=None, path_length=None, cos_incidence=None,
                 inverse_square: bool = True, vignetting: float = 0.0, principal_point=None,
                 min_cos: float = MIN_COS, rotation=None, local_size: tuple[int, int] = LOCAL_SIZE,
                 mode: str = "fragment", q_max: float | None = None):
        if mode not in MODES:
            raise InputError(f"ViewerMapPass mode {mode!r}: allowed {', '.join(MODES)}")
        wp = np.asarray(world_position, dtype=np.float64)
        ok = np.asarray(valid, dtype=bool)
        h, w = ok.shape
        self.ctx = ctx
        self.size = (w, h)
        inverse_square = bool(inverse_square and path_length is not None)
        path = np.zeros((h, w)) if path_length is None else np.asarray(path_length, dtype=np.float64)
        # q_max does not depend on the eye: the float64 reference computes it once
        _, self.q_max = brightness_mask(path, ok, cos_incidence=cos_incidence, inverse_square=inverse_square,
                                        vignetting=vignetting, principal_point=principal_point, min_cos=min_cos,
                                        q_max=q_max)
        # two RGBA32F inputs (two fetches a pixel): (S.xyz, L) with L > 0 exactly where lit (1 when
        # there is no path term), and (n.xyz, cos)
        lw = np.where(ok, np.maximum(path, 1e-20) if inverse_square else 1.0, 0.0)
        world = np.concatenate([np.where(ok[..., None], wp, 0.0), lw[..., None]], axis=-1).astype(np.float32)
        nrm = np.zeros((h, w, 3)) if normals is None else np.asarray(normals, dtype=np.float64)
        cos = np.zeros((h, w)) if cos_incidence is None else np.asarray(cos_incidence, dtype=np.float64)
        nc = np.concatenate([nrm, cos[..., None]], axis=-1).astype(np.float32)
        self._tex_in = [
            ctx.texture((w, h), 4, np.ascontiguousarray(world).tobytes(), dtype="f4"),
            ctx.texture((w, h), 4, np.ascontiguousarray(nc).tobytes(), dtype="f4"),
        ]
        self.map_texture = ctx.texture((w, h), 4, dtype="f4")
        self.brightness_texture = ctx.texture((w, h), 1, dtype="f4")
        for tex in self._tex_in:
            tex.filter = (ctx.NEAREST, ctx.NEAREST)
        self.mode = mode
        lx, ly = (int(x) for x in local_size)
        if mode == "compute":
            self.program = load_shader(ctx, "maps/viewer_map.comp", {"VSTK_LOCAL_X": lx, "VSTK_LOCAL_Y": ly})
        else:
            self.program = ctx.program(vertex_shader=shader_source("maps/viewer_map.vert"),
                                       fragment_shader=shader_source("maps/viewer_map.frag"))
            self._fbo = ctx.framebuffer(color_attachments=[self.map_texture, self.brightness_texture])
            self._vao = ctx.vertex_array(self.program, [])
        cx, cy = (w / 2.0, h / 2.0) if principal_point is None else (float(principal_point[0]),
                                                                     float(principal_point[1]))
        rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        uniforms = {
            "u_rotation": tuple(rot.T.ravel().astype(np.float32)),  # column-major: columns of W'
            "u_use_normal": normals is not None,
            "u_inverse_square": inverse_square,
            "u_incidence": cos_incidence is not None,
            "u_vignetting": float(vignetting),
            "u_min_cos": float(min_cos),
            "u_q_max": float(self.q_max),
            "u_principal": (cx, cy),
            "u_half_diag2": (w * w + h * h) / 4.0,
            "u_size": (w, h),
        }
        for name, value in uniforms.items():
            if name in self.program:
                self.program[name].value = value
        self._groups = ((w + lx - 1) // lx, (h + ly - 1) // ly)

    @classmethod
    def from_bake(cls, ctx, bake, venue=None, **kwargs) -> "ViewerMapPass":
        """A pass for a :class:`toolkit.bake.passes.ProjectorBake`, with the venue's declared effects.

        Without a venue every term the bake holds is used (inverse square; incidence if baked).
        """
        effects = set(venue.effects) if venue is not None else {"inverse_square", "incidence"}
        opts = dict(normals=bake.surface_normal,
                    path_length=bake.path_length if "inverse_square" in effects else None,
                    cos_incidence=bake.cos_incidence if "incidence" in effects else None)
        if venue is not None:
            proj = next((p for p in venue.projectors if p.name == bake.name), None)
            if proj is not None and "vignetting" in effects:
                opts["vignetting"] = float(proj.brightness.vignetting)
            if proj is not None and proj.lens.type == "pinhole":
                k = proj.lens.camera_matrix(tuple(proj.resolution))
                opts["principal_point"] = (k[0, 2], k[1, 2])
        opts.update(kwargs)
        return cls(ctx, bake.world_position, bake.hit, **opts)

    def update(self, eye) -> None:
        """Recompute the map and the brightness for a viewer at ``eye`` (3,) metres (asynchronous)."""
        e = _eye(eye)
        if "u_eye" in self.program:
            self.program["u_eye"].value = tuple(float(x) for x in e)
        if self.mode == "compute":
            for unit, tex in enumerate(self._tex_in):
                tex.bind_to_image(unit, read=True, write=False)
            self.map_texture.bind_to_image(2, read=False, write=True)
            self.brightness_texture.bind_to_image(3, read=False, write=True)
            self.program.run(*self._groups, 1)
            return
        import moderngl

        for unit, tex in enumerate(self._tex_in):
            tex.use(location=unit)
        previous = self.ctx.fbo if self.ctx.fbo is not None else self.ctx.detect_framebuffer(0)
        self._fbo.use()
        self.ctx.viewport = (0, 0) + self.size
        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
        self._vao.render(moderngl.TRIANGLES, vertices=3)
        previous.use()

    def read(self):
        """``(dirs (H, W, 3) float32, valid (H, W) bool, brightness (H, W) float32)`` back from the GPU."""
        w, h = self.size
        m = np.frombuffer(self.map_texture.read(), dtype=np.float32).reshape(h, w, 4)
        b = np.frombuffer(self.brightness_texture.read(), dtype=np.float32).reshape(h, w)
        return m[..., :3].copy(), m[..., 3] > 0.5, b.copy()

    def release(self) -> None:
        if self.mode == "fragment":
            self._vao.release()
            self._fbo.release()
        for tex in self._tex_in + [self.map_texture, self.brightness_texture]:
            tex.release()
        self.program.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()
