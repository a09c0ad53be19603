"""The fragment-pipeline backend of the GL rasterizer: GL's own rasterizer draws each primitive's
conservative footprint in map space; the fragment shader runs the exact sphere tests and the step.

Why: on llvmpipe a compute invocation per pixel and tile-list entry costs far more than a fragment of
GL's pipeline (the content benchmark's profile: the demo's list walk took 1.3 s at 2.1 entries a tile);
and a footprint follows the primitive, not the 8x8 tiles it touches, so a soup of small triangles
evaluates a few dozen pixels per triangle and needs no binning.

Per map (:meth:`FragmentBackend.map_changed`, from the rasterizer's map work): the inverse lookup
(:class:`toolkit.raster.frag_lookup.InverseLookup`, direction -> map pixel, for analytic and baked maps
alike) and the cones of the top binning level (culling) and of the ``BIG_TILE_PX`` level (the tiles of
the large primitives).

Per frame (:meth:`FragmentBackend.render`), after the shared float64 setup of
:meth:`toolkit.raster.gl_raster.Rasterizer._frame_setup` (the same records as the compute path):

1. ``frag_footprint.comp``: per primitive, culling against the top-level tile cones, then its map
   rect through the lookup: the bounding box of its vertices (a line's end points, a particle's rim)
   widened by the ramp margin :data:`MARGIN_PX`, a line's half width, and twice its measured
   non-linearity (edge midpoints and centroid looked up against the straight chords). Primitives that
   are large (rect over :data:`SMALL_PX`), curved (non-linearity over :data:`NONLIN_PX`) or whose
   lookups are unreliable (off the map, a seam, a direction the map sees twice) are flagged;
2. the flagged ones are binned on the CPU against the tiles of :data:`BIG_TILE_PX` px
   (:func:`toolkit.raster.binning.coarse_lists`, the compute path's conservative cap test) and drawn
   as one quad per (tile, primitive);
3. ``frag_draw.vert/.frag``: every footprint as an instanced quad; per fragment the tests of
   ``raster/fragment.glsl`` (the compute path's code); the depth test by a float32 depth key (inside
   fragments first, then by distance: raster.comp's key), the masks summed in fixed point
   (:data:`MSUM_SCALE`) by an atomic add;
4. ``frag_resolve.frag``: per pixel the winner's attributes and the rasterizer's ``out_buf`` /
   ``nrm_buf`` in the compute path's layout (so the Phong pass, ``shade.comp``, and every caller read
   the same), and ``out_texture`` (RGBA32F, premultiplied colour and coverage before Phong, texel row 0
   = picture row 0).

Depth mode only, one sample per pixel, direction maps (not world-position maps): the rasterizer
falls back to the compute path for the rest where the backend was not asked for explicitly.
"""

from __future__ import annotations

import time

import numpy as np

from toolkit.errors import InputError
from toolkit.gl import buffer_texture, float_depth, shader_source
from toolkit.gl.buffers import BufferPool
from toolkit.gl.shaders import set_uniform as _set
from toolkit.raster.binning import coarse_lists
from toolkit.raster.frag_lookup import InverseLookup
from toolkit.raster.primitives import FLAG_BUMP, FLAG_NORMAL, FLAG_TEXTURE, LINE, PARTICLE, TRI
from toolkit.raster.result import GLRasterResult, RasterResult

BACKENDS = ("compute", "fragment")
#: footprint widening (px) beyond the ramps (frag_footprint.comp: half a ramp unit past an edge, the
#: unit measured at the primitive's points) and twice the measured non-linearity: the lookup's
#: interpolation error and a guard
MARGIN_PX = 0.75
#: largest footprint box (px) drawn as one footprint; larger primitives go to their tiles (the
#: non-linearity bound, not this size, keeps a footprint conservative: 64 and 256 gave the compute
#: path's frames on the stress test of tests/raster/test_frag_raster.py; 256 drew the demo's mid-size
#: triangles as footprints, not as 30k tile quads)
SMALL_PX = 256.0
#: largest measured non-linearity (px) of a footprint (4 lost ramp pixels near the equirectangular
#: map's poles: the midpoint sampling under-estimates strongly varying curvature)
NONLIN_PX = 1.5
#: the tiles of the flagged primitives (px): the binning level of at least this size
BIG_TILE_PX = 16
#: fixed point of the summed masks (atomic adds are integer): 2^20, so 4096 fragments a pixel fit
MSUM_SCALE = 1048576.0
STEP_CODES = {"bstep": 0, "pstep": 1, "gpstep": 2}
RAMP_CODES = {"grad": 0, "fwidth": 1}


def unsupported(rast, hsr: str) -> str | None:
    """Why the fragment backend cannot render this frame of ``rast``, or ``None``."""
    if hsr != "depth":
        return f"hsr {hsr!r} (the fragment backend has the depth mode only)"
    if rast.supersample > 1:
        return f"supersample {rast.supersample} (the fragment backend takes one sample per pixel)"
    if rast.world is not None:
        return "a world-position map (the fragment backend takes direction maps)"
    return None


def available(ctx) -> bool:
    """Whether the context has what the backend needs (GL 4.5 through EGL: buffer textures, a float
    depth framebuffer)."""
    return buffer_texture.available(ctx) and float_depth.available(ctx)


class FragmentBackend:
    """The fragment-pipeline frame path of one :class:`toolkit.raster.gl_raster.Rasterizer` (its map,
    buffers and setup are the rasterizer's)."""

    def __init__(self, rast):
        if not available(rast.ctx):
            raise InputError("backend 'fragment' needs GL 4.5 through EGL (buffer textures, float depth)")
        self.r = rast
        ctx = self.ctx = rast.ctx
        W, H = rast.W, rast.H
        self.out_texture = ctx.texture((W, H), 4, dtype="f4")
        # two footprint targets, alternating frame to frame: a frame's resolve runs on the pixels its
        # depth says got a fragment, and the pixels the previous frame's depth says it wrote are cleared
        self.id_texs = [ctx.texture((W, H), 1, dtype="i4") for _ in range(2)]
        self.targets = [float_depth.FloatDepthTarget(ctx, (W, H), [t]) for t in self.id_texs]
        self.res_fbos = [t.framebuffer([self.out_texture]) for t in self.targets]
        self._last = 0
        #: the next frame clears every pixel (a new map, or a compute-path frame wrote out_buf)
        self.full_clear = True
        self.msum = ctx.buffer(bytes(4 * W * H))
        self._tex = {k: buffer_texture.BufferTexture(ctx, "rgba32f") for k in ("prim", "pbin", "map", "deriv")}
        self.lookup = InverseLookup(ctx, self._tex["map"])
        self._programs: dict = {}
        self._bufs = BufferPool(self.ctx)
        self._cull = None
        self.last_lists = {}

    # per map -------------------------------------------------------------------------------------
    def map_changed(self) -> dict:
        """Rebuild the inverse lookup and the culling / large-primitive cones for the rasterizer's
        current map; returns ``{"lookup": ms}``."""
        r = self.r
        t0 = time.perf_counter()
        if r.dirs is None:  # a map set from a texture: the grid's index buffers need it on the CPU
            mp = np.frombuffer(r.map_buf.read(), np.float32).reshape(r.H, r.W, 4)
            dirs, valid = mp[..., :3].astype(np.float64), mp[..., 3] > 0.5
        else:
            dirs, valid = r.dirs, r.valid
        self.lookup.build(r.map_buf, dirs, valid, r.pixel_angle)
        top = r._level_cones(len(r.levels) - 1, True)
        k = next((i for i, lv in enumerate(r.levels) if lv["px"] >= BIG_TILE_PX), len(r.levels) - 1)
        self.big_level = k
        lv = r.levels[k]
        ty, tx = np.divmod(np.arange(lv["n"]), lv["nx"])
        px = lv["px"]
        self.big_rects = np.stack([tx * px, ty * px, np.minimum((tx + 1) * px, r.W),
                                   np.minimum((ty + 1) * px, r.H)], axis=1).astype(np.float32)
        from toolkit.raster.frag_lookup import CULL_FACE, cull_table

        tab = cull_table(top, CULL_FACE)
        if self._cull is None:
            import moderngl

            self._cull = self.ctx.texture((3 * CULL_FACE, 2 * CULL_FACE), 1, dtype="f4")
            self._cull.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._cull.write(tab.tobytes())
        self.full_clear = True
        self.r.ctx.finish()
        return {"lookup": 1e3 * (time.perf_counter() - t0)}

    # per frame -----------------------------------------------------------------------------------
    def render(self, scene, eye, step: str, *, ramp: str, miter: bool, cull_back, readback: bool,
               setup: str, corners: str = "overlap") -> RasterResult:
        import moderngl

        r, ctx = self.r, self.ctx
        W, H = r.W, r.H
        t0 = time.perf_counter()
        S = r._frame_setup(scene, eye, "depth", cull_back, setup)
        ids = S.ids if S.ids is not None else np.arange(S.Pc, dtype=np.int32)
        N = len(ids)
        t1 = time.perf_counter()
        mat_buf = r._buffer("mats", S.mats)
        tex_buf = r._texture_buffer(S.texdata)
        light_buf = r._buffer("lights", S.lights)
        ids_buf = self._put("ids", ids.astype(np.int32))
        rect_buf = self._reserve("rects", 32 * max(N, 1))
        flag_buf = self._reserve("flags", 4 * max(N, 1))
        t2 = time.perf_counter()
        # 1. footprints
        self._tex["prim"].bind(S.prim_buf, 5)
        self._tex["pbin"].bind(S.pbin_buf, 6)
        self.lookup.texture.use(4)
        kinds = S.kinds
        kdefs = {"HAS_TRI": int(TRI in kinds), "HAS_LINE": int(LINE in kinds), "HAS_PARTICLE": int(PARTICLE in kinds)}
        fp = self._compute("raster/frag_footprint.comp", {**kdefs, "STEP": STEP_CODES[step]})
        self._tex["deriv"].bind(r.deriv_buf, 3)
        ids_buf.bind_to_storage_buffer(12)
        self._cull.use(7)
        rect_buf.bind_to_storage_buffer(14)
        flag_buf.bind_to_storage_buffer(15)
        from toolkit.raster.frag_lookup import CULL_FACE

        for k, v in (("n_inst", N), ("margin_px", MARGIN_PX), ("small_px", SMALL_PX), ("nonlin_px", NONLIN_PX),
                     ("lookup_face", self.lookup.face), ("cull_face", CULL_FACE), ("map_size", (W, H))):
            _set(fp, k, v)
        if N:
            fp.run(-(-N // 64))
            ctx.memory_barrier()
        flags = np.frombuffer(flag_buf.read(size=4 * N), np.int32) if N else np.zeros(0, np.int32)
        t_fp = time.perf_counter()
        # 2. the flagged primitives on their tiles (the compute path's cap test, in numpy)
        big = np.flatnonzero(flags == 1)
        n_big = 0
        if len(big):
            cones = r._level_cones(self.big_level, miter)
            off, lst = coarse_lists(cones, np.asarray(S.bin_axes)[big], np.asarray(S.bin_rec)[big])
            tiles = np.repeat(np.arange(len(cones)), np.diff(off))
            order = np.argsort(lst, kind="stable")  # in primitive order, as the small ones (ties: the first drawn)
            tiles, lst = tiles[order], lst[order]
            n_big = len(lst)
            big_ids = self._put("big_ids", ids[big[lst]].astype(np.int32))
            br = np.zeros((n_big, 2, 4), np.float32)
            br[:, 0] = self.big_rects[tiles]
            big_rects = self._put("big_rects", br)
        t_big = time.perf_counter()
        # 3. the footprints through GL's rasterizer
        fl = S.fl_cpu | S.gflags
        spec = {"STEP": STEP_CODES[step], "RAMP": RAMP_CODES[ramp], "MITER": int(bool(miter)), **kdefs,
                "MSUM_SCALE": f"{MSUM_SCALE:.1f}", "OVERLAP": int(corners == "overlap")}
        draw = self._raster("raster/frag_draw.vert", "raster/frag_draw.frag", spec)
        for b, buf in ((0, r.map_buf), (1, r.deriv_buf), (2, S.prim_buf), (4, S.pbin_buf), (7, r.out_buf),
                       (8, r.nrm_buf), (9, tex_buf), (10, mat_buf), (11, light_buf), (15, self.msum)):
            buf.bind_to_storage_buffer(b)
        self._tex["map"].bind(r.map_buf, 3)
        self._tex["deriv"].bind(r.deriv_buf, 6)
        self._tex["prim"].bind(S.prim_buf, 5)
        from toolkit.gl.context import bound_framebuffer

        prev_fbo = bound_framebuffer(ctx)  # rebound after the passes (toolkit.gl.context.bound_framebuffer)
        k, last = 1 - self._last, self._last
        self.targets[k].fbo.use()
        ctx.viewport = (0, 0, W, H)
        self.targets[k].clear_depth(1.0)
        ctx.enable_only(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"
        _set(draw, "size", (float(W), float(H)))
        _set(draw, "map_size", (W, H))
        vao = self._vao(draw)
        n_small = int((flags == 2).sum())
        if N:
            ids_buf.bind_to_storage_buffer(12)
            rect_buf.bind_to_storage_buffer(14)
            vao.render(moderngl.TRIANGLES, vertices=6, instances=N)
        if n_big:
            big_ids.bind_to_storage_buffer(12)
            big_rects.bind_to_storage_buffer(14)
            vao.render(moderngl.TRIANGLES, vertices=6, instances=n_big)
        ctx.memory_barrier()
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.finish()
        t_draw = time.perf_counter()
        # 4. resolve: the winners' attributes into out_buf / nrm_buf (the compute path's layout)
        rspec = {**spec, "NEED_TEX": int(bool(fl & FLAG_TEXTURE)), "NEED_NORMAL": int(bool(fl & FLAG_NORMAL)),
                 "NEED_BUMP": int(bool(fl & FLAG_BUMP))}
        clear = self._raster("raster/frag_fullscreen.vert", "raster/frag_resolve.frag",
                             {"CLEAR": 1, "NEED_NORMAL": 1, "STEP": 1})
        res = self._raster("raster/frag_fullscreen.vert", "raster/frag_resolve.frag", rspec)
        self.id_texs[k].use(1)
        self.targets[k].bind_depth(0)
        # the pixels the previous frame wrote (its depth), or all of them, to zeros; then this frame's
        # pixels (early depth test GREATER against its depth: the pixels that got a fragment)
        ctx.enable_only(moderngl.NOTHING if self.full_clear else moderngl.DEPTH_TEST)
        ctx.depth_func = ">"
        for prog, fbo in ((clear, self.res_fbos[last]), (res, self.res_fbos[k])):
            fbo.use()
            fbo.depth_mask = False
            ctx.viewport = (0, 0, W, H)
            _set(prog, "map_size", (W, H))
            self._vao(prog).render(moderngl.TRIANGLES, vertices=3)
            ctx.enable_only(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"  # moderngl's default: other passes of this context (the cube baseline) rely on it
        ctx.memory_barrier()
        self.msum.clear()  # the mask sums, for the next frame (a memset, not a store a pixel in the resolve)
        prev_fbo.use()
        self._last, self.full_clear = k, False
        r._dirty = r.live_tiles.copy()  # a compute-path frame next clears every tile it leaves empty
        ctx.finish()
        t_res = time.perf_counter()
        shading_ms = 0.0
        if any(m.shading == "phong" for m in scene.materials):
            shp = r._program("shading/shade.comp", {k: rspec[k] for k in ("HAS_TRI", "HAS_LINE", "HAS_PARTICLE",
                                                                         "NEED_TEX", "NEED_NORMAL", "NEED_BUMP")})
            _set(shp, "n_pixels", W * H)
            _set(shp, "n_lights", len(scene.lights))
            _set(shp, "ambient", tuple(float(a) for a in scene.ambient))
            shp.run(-(-W * H // 256))
            ctx.memory_barrier()
            ctx.finish()
            shading_ms = 1e3 * (time.perf_counter() - t_res)
        t3 = time.perf_counter()
        #: the instances of the last frame: footprints drawn as one quad, (tile, primitive) quads of the
        #: large ones, the flagged primitives (the benchmark's profile)
        self.last_lists = {"pairs": n_small + n_big, "tiles": 0, "mean": 0.0, "max": 0, "small": n_small,
                           "big pairs": n_big, "big prims": int(len(big))}
        r.last_lists = self.last_lists
        timings = {"setup": 1e3 * (t1 - t0), "upload": 1e3 * (t2 - t1), "gpu": 1e3 * (t3 - t2), "shading": shading_ms,
                   "setup_only": 1e3 * (S.tb - t0), "gpu_setup": 1e3 * (S.tb - S.tg),
                   "gpu_binning": 1e3 * (t_fp - t2), "coarse_binning": 1e3 * (t_big - t_fp),
                   "footprint": 1e3 * (t_fp - t2), "draw": 1e3 * (t_draw - t_big), "resolve": 1e3 * (t_res - t_draw)}
        # gpu counts the CPU binning of the large primitives too (it runs between GPU passes); the
        # compute path's coarse binning is in its setup time
        timings["gpu"] -= timings["coarse_binning"]
        timings["setup"] += timings["coarse_binning"]
        prims_out = S.prims if not S.F else None
        if not readback:
            timings["readback"] = 0.0
            return RasterResult(np.zeros((0, 0, 3)), np.zeros((0, 0)), np.zeros((0, 0)), prims=prims_out,
                                primitives=S.n_drawn, timings_ms=timings)
        from toolkit.projection.base import small_pages

        with small_pages():
            out = np.empty((H, W, 2, 4), np.float32)
        r.out_buf.read_into(out)
        res_ = GLRasterResult(color=out[..., 0, :3], coverage=out[..., 0, 3], depth=out[..., 1, 0],
                              fragment=out[..., 1, :], prims=prims_out, timings_ms=timings, primitives=S.n_drawn)
        res_.timings_ms["readback"] = 1e3 * (time.perf_counter() - t3)
        return res_

    # plumbing ------------------------------------------------------------------------------------
    def _compute(self, name, defines):
        key = ("c", name, tuple(sorted(defines.items())))
        if key not in self._programs:
            self._programs[key] = self.ctx.compute_shader(shader_source(name, defines))
        return self._programs[key]

    def _raster(self, vs, fs, defines):
        key = ("r", vs, fs, tuple(sorted(defines.items())))
        if key not in self._programs:
            prog = self.ctx.program(vertex_shader=shader_source(vs, defines), fragment_shader=shader_source(fs, defines))
            self._programs[key] = (prog, self.ctx.vertex_array(prog, []))
        return self._programs[key][0]

    def _vao(self, prog):
        return next(e[1] for e in self._programs.values() if isinstance(e, tuple) and e[0] is prog)

    def _put(self, name, data: np.ndarray):
        return self._bufs.put(name, data)

    def _reserve(self, name, nbytes):
        return self._bufs.reserve(name, nbytes)

    def release(self) -> None:
        for e in self._programs.values():
            if isinstance(e, tuple):
                e[1].release()
                e[0].release()
            else:
                e.release()
        self._programs.clear()
        for b in self._bufs.values():
            b.release()
        self._bufs.clear()
        for t in self._tex.values():
            t.release()
        self.lookup.release()
        if self._cull is not None:
            self._cull.release()
        for t in self.targets:
            t.release()
        self.out_texture.release()
        for t in self.id_texs:
            t.release()
        self.msum.release()
