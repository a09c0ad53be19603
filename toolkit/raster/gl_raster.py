"""The GL rasterizer: moderngl compute shaders with hierarchical tile binning.

Per map (:class:`Rasterizer`, again on :meth:`Rasterizer.set_map` for a dynamic map such as the
viewer map after the eye moved): the directions are uploaded, ``map_prep.comp`` computes the
derivative textures and gpstep's delta, and ``tile_cones.comp`` the bounding cones of the tiles of
every binning level (fine: ``tile`` px, then ``coarse`` times larger up to >= 128 px), for two ramp
margins (1.5 px with the miter test, 3.5 px without), and ``tile_corners.comp`` the finest tiles'
corner bounds and edge planes, all on the GPU (numpy twins: :func:`toolkit.raster.steps.map_derivatives`,
:func:`toolkit.raster.binning.tile_cones`, :func:`toolkit.raster.binning.tile_corners`).

Per frame (:meth:`Rasterizer.render`):

1. float64 setup: the unlit and Phong meshes on the GPU in the depth mode
   (:class:`toolkit.raster.gpu_setup.GpuTriangleSetup`: the eye subtracted in float64 on the CPU, then
   the same formulas in float64 compute passes, records in face order; with back faces culled, a
   winding pass first and the setup of the kept faces only); everything else on the CPU
   (:func:`toolkit.raster.primitives.build_primitives`: triangles oriented, sorted front to back),
   packed to float32 after them;
2. coarse binning in numpy (:func:`toolkit.raster.binning.coarse_lists`): ordered per-coarse-tile
   lists of the primitives whose bounding cap meets the tile's cone;
3. ``bin_refine.comp`` once per finer level: one invocation per parent tile walks its list once
   and appends each primitive to the lists of the children it may touch (cap against cone; at the
   finest level also the triangle's edges: a ramped edge against the cone with its ramp margin, a
   hard edge against the cone of the pixel centres and the tile's corner bound, and a triangle with
   hard edges only against the tile's edge planes), order preserved, no atomics or barriers;
4. ``raster.comp``: one invocation per pixel, one workgroup per fine tile and chunk of its list
   (:func:`toolkit.raster.dispatch.raster_plan`: chunks of :data:`CHUNK`, the last one by a 1- to 32-entry program),
   evaluates only the primitives of its tile's list, so the cost follows the covered pixels. The
   chunk is staged in shared memory and evaluated in straight-line code (a read at one index for the
   whole workgroup, outside loops, is one load on llvmpipe); the depth test keeps one unsigned key
   per pixel (distance bits, sign bit set where the pixel centre is outside); the pixel's state goes
   from chunk to chunk through a buffer. ``raster_clear.comp`` clears the tiles with an empty list
   that the previous frame wrote;
5. ``shade.comp``: per-pixel lighting of Phong-shaded materials.

Shaders are specialized per frame with ``#define`` s (step, hidden-surface mode, the primitive kinds
and attributes present): llvmpipe executes both sides of a divergent branch, so unused paths cost.
Reads at a per-invocation index (lists, records, map pixels, setup inputs) go through buffer
textures of the same buffers (:mod:`toolkit.gl.buffer_texture`) where the context has them:
llvmpipe loads such an SSBO element lane by lane behind branches, a texel with vector address
arithmetic (``buffer_textures=False``: the SSBOs, the same frames bit for bit).
"""

from __future__ import annotations

import dataclasses
import time
import types

import numpy as np

from toolkit.errors import InputError
from toolkit.gl import load_shader
from toolkit.gl import buffer_texture
from toolkit.gl.buffers import BufferPool
from toolkit.gl.shaders import context_programs
from toolkit.gl.shaders import set_uniform as _set
from toolkit.projection.base import small_pages
from toolkit.raster.binning import CONE_SETS, MARGIN_MITER_PX, MARGIN_PX, MARGIN_TIGHT_PX, coarse_lists, prim_bins
from toolkit.raster.dispatch import (  # noqa: F401  (re-exported: imported from here)
    CHUNK_SIZES,
    PACK_ROWS,
    PRIM_NQ,
    TextureCache,
    pack_lights,
    pack_materials,
    pack_primitives,
    raster_plan,
)
from toolkit.raster.fragments import DEFAULT_CORNER_MODEL
from toolkit.raster.gpu_setup import GpuTriangleSetup, gpu_meshes
from toolkit.raster.primitives import FLAG_BUMP, FLAG_NORMAL, FLAG_TEXTURE, LINE, PARTICLE, TRI, build_primitives
from toolkit.raster.topology import check_cull, resolve_cull
from toolkit.raster.reference import check_options
from toolkit.raster import steps as _steps
from toolkit.raster.steps import DEFAULT_TILE
from toolkit.raster.result import GLRasterResult, RasterResult

#: llvmpipe ends a shader invocation's loops after 65535 iterations in all (its loop limiter); every
#: list one invocation walks must be shorter (GPUs have no such limit)
LOOP_LIMIT = 65_000
#: primitives per raster pass (raster.comp evaluates a chunk in straight-line code). 32: a tile of
#: 17-32 primitives takes one workgroup, not two (llvmpipe pays about 4-5 us per 8x8 workgroup before
#: any test: staging, barrier, map loads, state); the raster passes of the fisheye benchmark frame took
#: 64 against 74 ms, mirror dome 94 against 107 ms (64 was slower: 159 ms). The front-to-back and sum
#: modes fetch every fragment's attributes: 32 unrolled copies of that code took LLVM minutes to
#: compile (textures, bump maps), so they keep 16
CHUNK = 32
CHUNK_ATTRS = 16
EDGE_TEST = True
EDGE_LEVELS = 1
#: the finest level's edge test takes the ramp margin only for the ramped edges (binning.glsl,
#: vs_cone_edges_overlap_hard): a hard edge masks every pixel behind it
HARD_EDGES = True
#: ... and bounds them by the tile's corners (tile_corners.comp) besides its cone
CORNER_TEST = True
BIN_GROUP = 8  # bin_refine.comp's workgroup size
#: ... and the triangles with ramped edges and no corner under 40 degrees against the tile's edge planes
#: with the ramp margin (binning.glsl, vs_tile_plane_apart_margin): a soup's triangles have ramped edges only
FAT_TEST = True
#: ... and the ramped edges against the tile's corner bound, widened by the ramp margin (binning.glsl,
#: vs_corner_edges_overlap_ramped)
RAMPED_CORNERS = True
RASTER_TEXFETCH = True
#: the coarser binning levels' cones merged from the finer level's (False: each from its pixels, as
#: before; the benchmark's A/B and the tests' reference)
MERGE_CONES = True
SERIAL_CONE_PX = 128  # tile cones up to this size: one invocation per tile (2 x 128^2 iterations < the limit)
STEP_CODES = {"bstep": 0, "pstep": 1, "gpstep": 2}
HSR_CODES = {"depth": 0, "front-to-back": 1, "sum": 2}
RAMP_CODES = {"grad": 0, "fwidth": 1}
#: where the triangles are set up: "auto" (the GPU for unlit and Phong meshes in the depth mode; the
#: CPU in the front-to-back and sum modes, whose result depends on the primitives' front-to-back
#: order: the accumulation, and which fragment's material lights a pixel), "gpu" (the same, an error in
#: the other modes), "cpu" (:func:`build_primitives` for everything; the result carries the float64
#: ``prims``)
SETUP_MODES = ("auto", "gpu", "cpu")


class Rasterizer:
    """A GL rasterizer bound to one perspective map.

    Parameters
    ----------
    ctx : moderngl.Context
        GL 4.3+ context, owned by the caller.
    dirs : (H, W, 3) float
        Unit directions in the scene's frame.
    valid : (H, W) bool
    tile : int, optional
        Fine tile size in pixels (4, 8 or 16; a workgroup has ``tile * tile`` invocations); default
        :data:`toolkit.raster.steps.DEFAULT_TILE`, the benchmark's fastest. It never changes the frame.
    coarse : int
        Refinement factor between the binning levels along each axis: fine tiles of ``tile`` pixels,
        then ``tile * coarse``, ... up to the first level of >= 128 px (binned in numpy). 2 (more,
        cheaper GPU levels) binned the benchmark's mirror-dome map in 59 ms against 73 ms with 4.
    delta_kind : {"grad", "eq3a"}
        Definition of gpstep's delta texture (see :func:`toolkit.raster.steps.delta_texture`); the
        default ``"grad"`` matches :func:`toolkit.raster.rasterize_reference`.
    supersample : int
        ``n``: rasterize ``n x n`` sub-pixel directions per pixel (an ``(n H, n W)`` map, the steps'
        ramps one sub-pixel wide) and box-filter them on the GPU (``resolve.comp``, the same filter as
        :func:`toolkit.raster.result.box_resolve`; only the resolved frame is read back): the accuracy
        knob past pstep's single-sample ramps, at about ``n^2`` times the raster cost.
    subpixel_map : ((n H, n W, 3), (n H, n W)), optional
        The sub-pixel directions and validity when the map has an exact model (else bilinear in the
        map, :func:`toolkit.raster.map_input.supersampled_map`).
    buffer_textures : bool, optional
        The binning passes read their per-entry data through buffer textures
        (:mod:`toolkit.gl.buffer_texture`) rather than the SSBOs; default: where the context has them.
        The lists are the same either way.
    world : toolkit.raster.map_input.WorldMap, optional
        A world-position map instead of ``dirs, valid`` (pass ``None`` for both): the raster pass forms
        each pixel's direction from its surface point and the eye given to :meth:`render`; a new eye
        recomputes the tile bounds only (O(tiles), ``world_bounds.comp``). Not with ``supersample > 1``.
        The attribute ``occlusion`` (a :class:`toolkit.maps.eye_depth.EyeDepthPass` whose ``active`` is set,
        for the same eye) adds the visibility test (surfaces hiding each other).
    backend : {"compute", "fragment"}, optional
        The frame path: ``"compute"`` (the tile lists walked by compute shaders, below) or
        ``"fragment"`` (:mod:`toolkit.raster.frag_raster`: each primitive's footprint in map space
        through GL's rasterizer, the same tests in the fragment shader; the depth mode at one sample a
        pixel on direction maps). Default :data:`toolkit.raster.steps.DEFAULT_BACKEND`; where the default
        is ``"fragment"`` and a frame or map needs what it lacks (front-to-back or sum, supersampling,
        a world-position map), the compute path renders it; asked for explicitly, that is an
        :class:`~toolkit.errors.InputError`. ``backend``: the one in use.
    """

    def __init__(self, ctx, dirs=None, valid=None, tile: int | None = None, *, coarse: int = 2,
                 delta_kind: str = "grad", supersample: int = 1, subpixel_map=None,
                 buffer_textures: bool | None = None, world=None, backend: str | None = None):
        tile = DEFAULT_TILE if tile is None else tile
        from toolkit.raster import frag_raster

        if backend is not None and backend not in frag_raster.BACKENDS:
            raise InputError(f"backend {backend!r} (allowed: {', '.join(frag_raster.BACKENDS)})")
        self._backend_asked = backend is not None
        self.backend = _steps.DEFAULT_BACKEND if backend is None else backend  # read per call: the default may move
        self._frag = None
        self.world = world
        self._world_eye = None
        self.occlusion = None  # world maps: the eye's depth cube (toolkit.maps.eye_depth), set by the caller
        if world is not None:
            if supersample != 1:
                raise InputError(f"supersample {supersample} with a world-position map (allowed: 1)")
            if dirs is not None or valid is not None:
                raise InputError("Rasterizer: give either dirs and valid or world, not both")
            valid = world.valid
            dirs = np.zeros((0, 0, 3))
        dirs = np.asarray(dirs, dtype=np.float64)
        valid = np.asarray(valid, dtype=bool)
        if world is None and (dirs.ndim != 3 or dirs.shape[2] != 3 or valid.shape != dirs.shape[:2]):
            raise InputError(f"perspective map: dirs {dirs.shape} and valid {valid.shape} (expected (H, W, 3) and (H, W))")
        if tile not in (4, 8, 16):
            raise InputError(f"tile {tile} (allowed: 4, 8, 16)")
        if supersample not in (1, 2, 3, 4):
            raise InputError(f"supersample {supersample} (allowed: 1, 2, 3, 4 sub-samples per pixel along each axis)")
        self.supersample = int(supersample)
        self.out_size = valid.shape  # (H, W) of the frames returned
        if supersample > 1:
            from toolkit.raster.map_input import supersampled_map

            if subpixel_map is not None:
                dirs, valid = (np.asarray(subpixel_map[0], dtype=np.float64), np.asarray(subpixel_map[1], dtype=bool))
                want = (self.out_size[0] * supersample, self.out_size[1] * supersample)
                if valid.shape != want or dirs.shape != want + (3,):
                    raise InputError(f"subpixel_map {dirs.shape} / {valid.shape}: expected {want + (3,)} / {want}")
            else:
                dirs, valid = supersampled_map(dirs, valid, supersample)
        if delta_kind not in ("eq3a", "grad"):
            raise InputError(f"delta_kind {delta_kind!r} (allowed: eq3a, grad)")
        self.ctx = ctx
        self.H, self.W = valid.shape
        self.tile, self.coarse = tile, coarse
        self._programs: dict = context_programs(ctx)  # shared by the rasterizers of this context
        self.programs_used: set = set()  # (name, defines) of the programs this rasterizer asked for
        self._bufs = BufferPool(self.ctx, GROW_BYTES)  # per-frame records and lists, kept and grown
        self._tex_cache = TextureCache()  # the packed textures, uploaded once while they do not change
        self._gpu_setup: GpuTriangleSetup | None = None
        if buffer_textures is None:
            buffer_textures = buffer_texture.available(ctx)
        self._btex = ({k: buffer_texture.BufferTexture(ctx, f) for k, f in
                       (("prim", "rgba32f"), ("pbin", "rgba32f"), ("plist", "r32i"), ("flist", "r32i"),
                        ("map", "rgba32f"), ("deriv", "rgba32f"), ("pixg", "rgba32f"), ("pass", "rgba32i"),
                        ("fine", "rg32i"), ("state", "rgba32ui"), ("tex", "r32f"), ("mat", "rgba32f"),
                        ("light", "rgba32f"), ("out", "rgba32f"), ("nrm", "rgba32f"), ("cones", "rgba32f"),
                        ("corners", "rgba32f"), ("prec", "rg32i"))} if buffer_textures else None)
        self._prep = self._program("raster/map_prep.comp", {"DELTA_KIND": 0 if delta_kind == "eq3a" else 1})
        # tile cones: one invocation per tile up to 128 px (2 x 16384 loop iterations), a workgroup per tile
        # above (llvmpipe's 65535-iteration limit and its costly barriers on many small workgroups)
        self._cones = self._program("raster/tile_cones.comp", {"SERIAL": 0})
        self._cones_serial = self._program("raster/tile_cones.comp", {"SERIAL": 1})
        self._cones_merge = self._program("raster/tile_cones.comp", {"MERGE": 1})
        self._corners = self._program("raster/tile_corners.comp", {})
        self.delta_kind = delta_kind
        # a world-position map: map_buf holds the packed surface points (16 bytes a pixel, as the map);
        # the raster pass forms directions and derivatives itself
        self.map_buf = ctx.buffer(reserve=self.H * self.W * 16)
        self.deriv_buf = ctx.buffer(reserve=16 if world is not None else self.H * self.W * 32)
        # (G, delta; -1 invalid), tile-major (map_prep.comp): read by gpstep and bstep; the pixels of the
        # edge tiles past the map stay invalid
        n_fine = -(-self.H // tile) * -(-self.W // tile) * tile * tile
        pix_init = np.zeros((1 if world is not None else n_fine, 4), np.float32)
        pix_init[:, 3] = -1.0
        self.pixg_buf = ctx.buffer(pix_init.tobytes())
        # binning levels: fine tiles of `tile` px, then `coarse` times larger until >= 128 px; the
        # top level is binned in numpy, the others on the GPU. Cones for each ramp margin (CONE_SETS): True
        # the miter test's, False without it, "tight" the miter test's for frames of triangles only (a
        # world map's are made per eye by world_bounds.comp, a direction map's once by tile_cones.comp)
        self.levels = []
        px = tile
        while True:
            lv = {"px": px, "ny": -(-self.H // px), "nx": -(-self.W // px)}
            lv["n"] = lv["ny"] * lv["nx"]
            for key in CONE_SETS:
                lv[("buf", key)] = ctx.buffer(reserve=lv["n"] * 32)
            self.levels.append(lv)
            if px >= 128 or (lv["nx"] == 1 and lv["ny"] == 1):
                break
            px *= coarse
        self.tiles_y, self.tiles_x = self.levels[0]["ny"], self.levels[0]["nx"]
        self.n_tiles = self.levels[0]["n"]
        # the finest tiles' corner bounds (tile_corners.comp) for the hard edges' test
        self.corner_buf = ctx.buffer(reserve=self.n_tiles * 128)
        for k in range(len(self.levels) - 1):  # parent (coarser level) of every tile
            lv, up = self.levels[k], self.levels[k + 1]
            ty, tx = np.divmod(np.arange(lv["n"]), lv["nx"])
            lv["parent"] = (ty // coarse) * up["nx"] + tx // coarse
        self.out_buf = ctx.buffer(reserve=self.H * self.W * 32)
        # the box-filtered frame of a supersampled map (resolve.comp), the one read back
        self.res_buf = ctx.buffer(reserve=self.out_size[0] * self.out_size[1] * 32) if supersample > 1 else None
        self.nrm_buf = ctx.buffer(reserve=self.H * self.W * 16)
        if self.backend == "fragment":
            why = ("supersample > 1" if supersample > 1 else "a world-position map" if world is not None
                   else None if frag_raster.available(ctx) else "no GL 4.5 buffer textures / float depth")
            if why is None:
                self._frag = frag_raster.FragmentBackend(self)
            elif self._backend_asked:
                raise InputError(f"backend 'fragment' with {why} (allowed: backend 'compute')")
            else:
                self.backend = "compute"  # the default where the fragment backend cannot run
        if world is not None:
            from toolkit.raster.world_gl import world_init

            world_init(self)
        else:
            self._set_map_arrays(dirs, valid)

    def set_map(self, dirs, valid) -> dict:
        """Replace the map (same size): a dynamic map, e.g. the viewer map after the eye moved.

        Everything per map runs again on the GPU (derivatives, gpstep's delta, the tile cones of every
        binning level); only the top level's cones (a few hundred tiles) come back for the numpy
        coarse binning. Returns the stage times in ms (``upload``, ``gpu``).
        """
        if self.world is not None:
            raise InputError("set_map: this rasterizer reads a world-position map (its eye is render's)")
        dirs = np.asarray(dirs, dtype=np.float64)
        valid = np.asarray(valid, dtype=bool)
        if self.supersample > 1:
            from toolkit.raster.map_input import supersampled_map

            dirs, valid = supersampled_map(dirs, valid, self.supersample)
        if valid.shape != (self.H, self.W) or dirs.shape != (self.H, self.W, 3):
            raise InputError(f"set_map: map {dirs.shape} / {valid.shape}, this rasterizer's is {(self.H, self.W, 3)} "
                             "(a new size needs a new Rasterizer)")
        return self._set_map_arrays(dirs, valid)

    def set_map_texture(self, texture) -> dict:
        """Replace the map from a GPU texture, with no CPU round trip: RGBA32F of the map's size, R, G, B
        the unit direction and A the validity (0 or 1), e.g. ``ViewerMapPass.map_texture`` after
        ``update(eye)``. Copied on the GPU into the rasterizer's map buffer, then as :meth:`set_map`.
        Not with ``supersample > 1`` (the sub-pixel map is made on the CPU).
        """
        if self.supersample > 1:
            raise InputError("set_map_texture: not with supersample > 1 (use set_map)")
        if self.world is not None:
            raise InputError("set_map_texture: this rasterizer reads a world-position map")
        if tuple(texture.size) != (self.W, self.H) or texture.components != 4 or texture.dtype != "f4":
            raise InputError(f"set_map_texture: texture {texture.size[0]}x{texture.size[1]}, {texture.components} "
                             f"components, {texture.dtype} (expected {self.W}x{self.H}, 4 components, f4)")
        t0 = time.perf_counter()
        texture.read_into(self.map_buf)
        self.dirs = self.valid = None  # the map lives on the GPU only
        t1 = time.perf_counter()
        return self._gpu_map_work(t0, t1)

    def _set_map_arrays(self, dirs, valid) -> dict:
        t0 = time.perf_counter()
        ok = valid & np.isfinite(dirs).all(axis=-1)  # a non-finite direction is an invalid pixel
        dirs = np.where(ok[..., None], dirs, 0.0)
        self.dirs, self.valid = dirs, ok
        mp = np.empty((self.H, self.W, 4), np.float32)
        mp[..., :3] = dirs
        mp[..., 3] = ok
        self.map_buf.write(mp)
        return self._gpu_map_work(t0, time.perf_counter())

    def _gpu_map_work(self, t0: float, t1: float) -> dict:
        ctx = self.ctx
        self.map_buf.bind_to_storage_buffer(0)
        self.deriv_buf.bind_to_storage_buffer(1)
        self.pixg_buf.bind_to_storage_buffer(2)
        self._prep["size"] = (self.W, self.H)
        _set(self._prep, "tile", self.tile)
        _set(self._prep, "tiles_x", -(-self.W // self.tile))
        self._prep.run(-(-self.W // 16), -(-self.H // 16))
        ctx.memory_barrier()
        # the finest level's cones from its pixels; each coarser one from the cones below it (O(tiles):
        # every level from the pixels was 0.48 of the 0.95 s a 1920x1080 map took on llvmpipe)
        for k, lv in enumerate(self.levels):
            merge = k > 0 and MERGE_CONES
            serial = merge or lv["px"] <= SERIAL_CONE_PX
            cones = self._cones_merge if merge else (self._cones_serial if serial else self._cones)
            _set(cones, "size", (self.W, self.H))
            _set(cones, "margins", (float(MARGIN_MITER_PX), float(MARGIN_PX), float(MARGIN_TIGHT_PX)))
            lv[("buf", True)].bind_to_storage_buffer(2)
            lv[("buf", False)].bind_to_storage_buffer(3)
            lv[("buf", "tight")].bind_to_storage_buffer(5)
            _set(cones, "tile", lv["px"])
            _set(cones, "ntiles", (lv["nx"], lv["ny"]))
            if merge:
                below = self.levels[k - 1]
                below[("buf", True)].bind_to_storage_buffer(4)
                _set(cones, "ntiles_below", (below["nx"], below["ny"]))
                _set(cones, "coarse", lv["px"] // below["px"])
                ctx.memory_barrier()  # the level below is written
            cones.run(-(-lv["n"] // 64) if serial else lv["n"])
        self.corner_buf.bind_to_storage_buffer(2)
        _set(self._corners, "size", (self.W, self.H))
        _set(self._corners, "tile", self.tile)
        _set(self._corners, "ntiles", (self.tiles_x, self.tiles_y))
        self._corners.run(-(-self.n_tiles // 64))
        ctx.memory_barrier()
        for lv in self.levels:  # CPU copies are stale now
            for key in CONE_SETS:
                lv.pop(("cones", key), None)
        top = self.levels[-1]
        for key in CONE_SETS:
            self._level_cones(len(self.levels) - 1, key)
        # the map's largest pixel angle (the top level's tiles cover every pixel)
        self.pixel_angle = float(top[("cones", True)][:, 1, 2].max()) if top["n"] else 0.0
        # tiles without a valid pixel never get a primitive: their output is cleared here, once per map
        self.live_tiles = self._level_cones(0, True)[:, 0, 3] >= 0
        # tiles whose output a frame wrote: the next frame clears those of them it leaves empty (a tile
        # empty frame after frame, the sky around an object, is cleared once)
        self._dirty = np.zeros(self.n_tiles, bool)
        self._clear_all_tiles()
        out = {"upload": 1e3 * (t1 - t0), "gpu": 1e3 * (time.perf_counter() - t1)}
        if self._frag is not None:  # the fragment backend's inverse lookup of this map
            out.update(self._frag.map_changed())
        return out

    def _clear_all_tiles(self) -> None:
        """Clear the output of every tile (a new map: no frame has written it yet)."""
        every = np.arange(self.n_tiles)
        ent = np.stack([every, np.full_like(every, -1), np.zeros_like(every), np.ones_like(every)], axis=1)
        self._buffer("pass_tiles", ent.astype(np.int32)).bind_to_storage_buffer(14)
        self.out_buf.bind_to_storage_buffer(7)
        self.nrm_buf.bind_to_storage_buffer(8)
        clear = self._program("raster/raster_clear.comp", {"TILE": self.tile, "NEED_NORMAL": 1})
        _set(clear, "size", (self.W, self.H))
        _set(clear, "tiles_x", self.tiles_x)
        _set(clear, "tile_base", 0)
        clear.run(self.n_tiles)
        self.ctx.memory_barrier()

    def _level_cones(self, k: int, key) -> np.ndarray:
        """Cones ``(n, 2, 4)`` of binning level ``k`` on the CPU (the top level's are kept; finer ones are
        read back when a frame needs them, see :meth:`render`); ``key``: one of :data:`binning.CONE_SETS`."""
        lv = self.levels[k]
        if ("cones", key) not in lv:
            lv[("cones", key)] = np.frombuffer(lv[("buf", key)].read(), dtype=np.float32).reshape(-1, 2, 4).astype(np.float64)
        return lv[("cones", key)]

    def derivatives(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The GPU-computed ``dG/dx (H, W, 3)``, ``dG/dy (H, W, 3)`` and delta ``(H, W)`` (float32)."""
        d = np.frombuffer(self.deriv_buf.read(), dtype=np.float32).reshape(self.H, self.W, 2, 4)
        return d[..., 0, :3].copy(), d[..., 1, :3].copy(), d[..., 0, 3].copy()

    def _program(self, name, defines):
        """The compute program ``name`` with ``defines``, compiled once per context (every dispatch sets
        the uniforms it reads right before it runs, so rasterizers can share one)."""
        key = (name, tuple(sorted(defines.items())))
        self.programs_used.add(key)
        if key not in self._programs:
            self._programs[key] = load_shader(self.ctx, name, defines)
        return self._programs[key]

    def _buffer(self, name, data: np.ndarray):
        return self._bufs.put(name, data)

    def _texture_buffer(self, texdata: np.ndarray):
        """The buffer of the frame's texture data ``texdata`` (:meth:`_frame_setup`'s): written only when
        the materials' textures changed since it was last written (:class:`TextureCache`)."""
        c = self._tex_cache
        buf = self._bufs.get("tex")
        if c.uploaded is not None and buf is c.uploaded and c.textures is not None and c.textures[1] is texdata:
            return buf
        c.uploaded = self._buffer("tex", texdata)
        return c.uploaded

    def _reserve(self, name, nbytes):
        return self._bufs.reserve(name, nbytes)

    def _frame_setup(self, scene, eye, hsr: str, cull_back, setup: str):
        """The float64 setup of one frame, shared by both backends: the GPU triangle setup of the unlit and
        Phong meshes (depth mode), the CPU primitives of the rest, packed into the ``prims`` / ``pbin``
        buffers; returns a namespace (``prims``, ``Pc``, ``F``, ``n_drawn``, ``prim_buf``, ``pbin_buf``,
        ``gflags``, ``fl_cpu``, ``ids`` (the drawn records, ``None``: all ``Pc``), ``bin_axes``, ``bin_rec``,
        ``mats``, ``texdata``, ``lights``, ``kinds`` (the primitive kinds drawn), times ``tg``, ``tb``)."""
        ctx = self.ctx
        gidx = gpu_meshes(scene) if setup != "cpu" and hsr == "depth" else []
        if gidx:
            g = set(gidx)
            rest = dataclasses.replace(scene, meshes=[m for i, m in enumerate(scene.meshes) if i not in g])
        else:
            rest = scene
        prims = build_primitives(rest, eye, cull_back=cull_back, by_kind=hsr != "front-to-back",
                                 sort_sprites=hsr != "depth")
        Pc = len(prims)
        F = int(sum(len(scene.meshes[i].faces) for i in gidx))
        P = F + Pc
        self._pack = rec = pack_primitives(prims, out=getattr(self, "_pack", None))
        mats, texdata = pack_materials(scene.materials, self._tex_cache.get(scene.materials)[0])
        lights = pack_lights(scene.lights, eye)
        bins = prim_bins(prims, self.pixel_angle)
        # binning records (cap axis, b); b as -1 - b for lines and particles (no edge test)
        pbin = np.empty((Pc, 4), np.float32)
        pbin[:, :3] = prims.cap[:, :3]
        pbin[:, 3] = np.where(prims.kind == TRI, bins[:, 2], -1.0 - bins[:, 2])
        prim_buf = self._reserve("prims", 4 * PRIM_NQ * 4 * max(P, 1))
        pbin_buf = self._reserve("pbin", 16 * max(P, 1))
        if Pc:
            prim_buf.write(rec.tobytes(), offset=4 * PRIM_NQ * 4 * F)
            pbin_buf.write(pbin.tobytes(), offset=16 * F)
        tg = time.perf_counter()
        gflags, n_drawn = 0, Pc
        fl_cpu = int(np.bitwise_or.reduce(prims.flags)) if Pc else 0
        if F:
            if self._gpu_setup is None:
                self._gpu_setup = GpuTriangleSetup(ctx)
            _, gbin, drawn, gflags, gb_all = self._gpu_setup.run(scene, eye, prim_buf, pbin_buf, cull_back=cull_back,
                                                                 idx=gidx, other_flags=fl_cpu)
            kept = np.flatnonzero(drawn)
            n_drawn += len(kept)
            bg = gb_all[kept]
            gb = np.zeros((len(kept), 4))
            gb[:, 0], gb[:, 1], gb[:, 2] = np.cos(bg), np.sin(bg), bg
            ids = np.concatenate([kept, F + np.arange(Pc)]).astype(np.int32)
            bin_axes = np.concatenate([gbin[kept, :3], prims.cap[:, :3].astype(np.float32)])
            bin_rec = np.concatenate([gb, bins])
        else:
            ids, bin_axes, bin_rec = None, prims.cap[:, :3], bins
        kinds = set(np.unique(prims.kind).tolist()) | ({TRI} if n_drawn > Pc else set())
        tb = time.perf_counter()
        return types.SimpleNamespace(prims=prims, Pc=Pc, F=F, n_drawn=n_drawn, prim_buf=prim_buf, pbin_buf=pbin_buf,
                                     gflags=gflags, fl_cpu=fl_cpu, ids=ids, bin_axes=bin_axes, bin_rec=bin_rec,
                                     mats=mats, texdata=texdata, lights=lights, kinds=kinds, tg=tg, tb=tb)

    def render(self, scene, eye, step: str = "pstep", hsr: str = "depth", *, ramp: str = "grad",
               miter: bool = True, cull_back="auto", readback: bool = True, setup: str = "auto",
               corners: str = DEFAULT_CORNER_MODEL) -> RasterResult:
        """Rasterize one frame of ``scene`` seen from ``eye (3,)`` (world metres).

        Returns a :class:`RasterResult` (float32 arrays; ``prims`` the frame's primitives) with
        ``timings_ms`` = ``setup``, ``upload``, ``gpu`` (binning + raster + shading, finished), ``shading``
        (the per-pixel lighting pass alone, 0 without Phong materials) and ``readback``. ``readback=False`` leaves the arrays empty (for timing the GPU work).
        ``corners``: how a triangle's edge ramps combine (:data:`toolkit.raster.fragments.CORNER_MODELS`).
        ``cull_back``: False (two-sided), True (every back face culled) or "auto" (the default: the back
        faces of the closed parts the eye cannot see into, :func:`toolkit.raster.topology.auto_cull`; in
        the depth and front-to-back modes only: the sum mode adds hidden surfaces too).
        """
        check_options(step, hsr, ramp, corners)
        check_cull(cull_back)
        cull_back = resolve_cull(cull_back, hsr)
        if setup not in SETUP_MODES:
            raise InputError(f"setup {setup!r} (allowed: {', '.join(SETUP_MODES)})")
        if setup == "gpu" and hsr != "depth":
            raise InputError(f"setup 'gpu' with hsr {hsr!r} (allowed: depth): this mode needs the CPU's front-to-back sort")
        if self._frag is not None:
            from toolkit.raster.frag_raster import unsupported

            why = unsupported(self, hsr)
            if why is None:
                return self._frag.render(scene, np.asarray(eye, dtype=np.float64).reshape(3), step, ramp=ramp,
                                         miter=miter, cull_back=cull_back, readback=readback, setup=setup,
                                         corners=corners)
            if self._backend_asked:
                raise InputError(f"backend 'fragment' with {why} (allowed: backend 'compute')")
            self._frag.full_clear = True  # this frame writes out_buf by tiles: the next fragment frame clears all
        ctx = self.ctx
        t0 = time.perf_counter()
        eye = np.asarray(eye, dtype=np.float64).reshape(3)
        t_move = 0.0
        if self.world is not None:  # a new eye: the tile bounds, O(tiles)
            from toolkit.raster.world_gl import world_move

            t_move = world_move(self, eye)
            t0 = time.perf_counter()
        # the GPU sets up the unlit and Phong meshes (the depth mode needs no sort); the CPU the rest
        # (flat and Gouraud meshes are lit on the CPU; lines, particles), packed after them
        S = self._frame_setup(scene, eye, hsr, cull_back, setup)
        (prims, Pc, F, n_drawn, prim_buf, pbin_buf, gflags, fl_cpu, ids, bin_axes, bin_rec, mats, texdata, lights, tg,
         tb) = (S.prims, S.Pc, S.F, S.n_drawn, S.prim_buf, S.pbin_buf, S.gflags, S.fl_cpu, S.ids, S.bin_axes, S.bin_rec,
                S.mats, S.texdata, S.lights, S.tg, S.tb)

        # the cones of this frame's margin: a frame of triangles only under the miter test takes the
        # tight ones (MARGIN_TIGHT_PX); lines and particles reach further (binning.MARGIN_TIGHT_PX)
        kinds = S.kinds
        cone_key = "tight" if (miter and not (kinds - {TRI})) else bool(miter)
        self.last_margin_px = (MARGIN_TIGHT_PX if cone_key == "tight" else MARGIN_MITER_PX if miter else MARGIN_PX)

        def top_lists(k):
            off, lst = coarse_lists(self._level_cones(k, cone_key), bin_axes, bin_rec)
            return off, (lst if ids is None else ids[lst])

        # the CPU bins the top level; a GPU invocation then walks one parent list, so no list may be
        # longer than llvmpipe's 65535 loop iterations per invocation: bin finer levels on the CPU too
        # until every list fits
        k_top = len(self.levels) - 1
        coff, clist = top_lists(k_top)
        while k_top > 0 and int(np.diff(coff).max(initial=0)) > LOOP_LIMIT:
            k_top -= 1
            coff, clist = top_lists(k_top)
        if int(np.diff(coff).max(initial=0)) > LOOP_LIMIT:
            raise InputError(f"{int(np.diff(coff).max())} primitives overlap one {self.tile}-px tile of the map "
                             f"(at most {LOOP_LIMIT}: llvmpipe's loop limit); use a smaller tile or fewer primitives")
        levels = self.levels[:k_top + 1]
        ccount = np.diff(coff).astype(np.int64)
        recs = [np.stack([coff[:-1], ccount], axis=1).astype(np.int32)]
        caps = [ccount]
        for lv in levels[-2::-1]:  # capacities: a tile's list is at most its top-level ancestor's
            cap = caps[-1][lv["parent"]]
            rec_ = np.zeros((lv["n"], 2), np.int32)
            rec_[1:, 0] = np.cumsum(cap)[:-1]
            caps.append(cap)
            recs.append(rec_)
        t1 = time.perf_counter()
        list_bufs = [self._buffer("list0", clist)]
        rec_bufs = [self._buffer("rec0", recs[0])]
        for k in range(1, len(recs)):
            rec_bufs.append(self._buffer(f"rec{k}", recs[k]))
            list_bufs.append(self._reserve(f"list{k}", 4 * max(int(caps[k].sum()), 1)))
        mat_buf = self._buffer("mats", mats)
        tex_buf = self._texture_buffer(texdata)
        light_buf = self._buffer("lights", lights)
        t2 = time.perf_counter()
        for b, buf in ((0, self.map_buf), (1, self.deriv_buf), (2, prim_buf), (4, pbin_buf), (7, self.out_buf),
                       (8, self.nrm_buf), (9, tex_buf), (10, mat_buf), (11, light_buf)):
            buf.bind_to_storage_buffer(b)
        defines = {"STEP": STEP_CODES[step], "RAMP": RAMP_CODES[ramp], "MITER": int(bool(miter)),
                   "HSR": HSR_CODES[hsr], "TILE": self.tile, "OVERLAP": int(corners == "overlap")}
        world_defs = {}
        if self.world is not None:
            from toolkit.raster.world_gl import world_defines

            world_defs = world_defines(self)
        fl = fl_cpu | gflags
        defines.update({"HAS_TRI": int(TRI in kinds), "HAS_LINE": int(LINE in kinds),
                        "HAS_PARTICLE": int(PARTICLE in kinds), "NEED_TEX": int(bool(fl & FLAG_TEXTURE)),
                        "NEED_NORMAL": int(bool(fl & FLAG_NORMAL)), "NEED_BUMP": int(bool(fl & FLAG_BUMP))})
        # buffer textures where every buffer they view fits in one (GL_MAX_TEXTURE_BUFFER_SIZE texels;
        # the lists of a huge scene may not): else this frame reads the SSBOs
        fit = lambda b, f: buffer_texture.fits(ctx, b, f)  # noqa: E731
        bin_tex = (self._btex is not None and fit(prim_buf, "rgba32f") and fit(pbin_buf, "rgba32f")
                   and all(fit(b, "r32i") for b in list_bufs) and fit(self.corner_buf, "rgba32f")
                   and all(fit(lv[("buf", cone_key)], "rgba32f") for lv in levels))
        if bin_tex:  # units as in bin_refine.comp
            self._btex["prim"].bind(prim_buf, 5)
            self._btex["pbin"].bind(pbin_buf, 6)
        chain = levels[::-1]
        for k in range(1, len(chain)):
            child, parent = chain[k], chain[k - 1]
            edge = int(k >= len(chain) - EDGE_LEVELS and EDGE_TEST)
            binp = self._program("raster/bin_refine.comp", {"TEXFETCH": int(bin_tex),
                                                             "FACTOR": self.coarse, "EDGE_TEST": edge,
                                                             "BIN_GROUP": BIN_GROUP,
                                                             "HARD_EDGES": int(HARD_EDGES),
                                                             "ALL_HARD": int(step == "bstep"),
                                                             "FAT_TEST": int(FAT_TEST),
                                                             "RAMPED_CORNERS": int(RAMPED_CORNERS),
                                                             "CORNERS": int(CORNER_TEST and edge
                                                                            and k == len(chain) - 1)})
            _set(binp, "margin_px", float(self.last_margin_px))
            child[("buf", cone_key)].bind_to_storage_buffer(3)
            list_bufs[k - 1].bind_to_storage_buffer(5)
            if bin_tex:  # units as in bin_refine.comp
                self._btex["plist"].bind(list_bufs[k - 1], 7)
                self._btex["cones"].bind(child[("buf", cone_key)], 13)
                self._btex["corners"].bind(self.corner_buf, 14)
                self._btex["prec"].bind(rec_bufs[k - 1], 15)
            rec_bufs[k - 1].bind_to_storage_buffer(6)
            list_bufs[k].bind_to_storage_buffer(12)
            rec_bufs[k].bind_to_storage_buffer(13)
            self.corner_buf.bind_to_storage_buffer(16)
            _set(binp, "n_child", child["n"])
            _set(binp, "n_parent", parent["n"])
            _set(binp, "child_x", child["nx"])
            _set(binp, "parent_x", parent["nx"])
            binp.run(-(-parent["n"] // BIN_GROUP))  # one invocation per parent tile
            ctx.memory_barrier()
        if len(chain) == 1:
            list_bufs[0].bind_to_storage_buffer(12)
            rec_bufs[0].bind_to_storage_buffer(13)
        ctx.finish()
        t_bin = time.perf_counter()
        # raster passes: every tile's list in chunks of CHUNK and a last chunk of 4 to CHUNK entries (CHUNK_SIZES)
        # (the smallest program that holds it: a padded position costs as much as a primitive); the k-th
        # chunks of all tiles go together, k in order (the state passes from chunk to chunk). The fine
        # counts come back for this (8 bytes a tile); tiles with an empty list are cleared.
        if len(chain) == 1:
            counts = recs[0][:, 1].astype(np.int64)
        else:
            counts = np.frombuffer(rec_bufs[-1].read(), dtype=np.int32).reshape(-1, 2)[:self.n_tiles, 1].astype(np.int64)
        busy = counts > 0
        #: the fine tile lists of the last frame: listed (tile, primitive) pairs, non-empty tiles, their mean
        #: and longest list (the benchmark's profile; a list's length is what each of its pixels evaluates)
        self.last_lists = {"pairs": int(counts.sum()), "tiles": int(busy.sum()),
                           "mean": float(counts[busy].mean()) if busy.any() else 0.0, "max": int(counts.max(initial=0))}
        plan, n_slots = raster_plan(counts, CHUNK if hsr == "depth" else min(CHUNK, CHUNK_ATTRS), self.live_tiles & self._dirty)
        self._dirty = counts > 0
        pass_buf = self._buffer("pass_tiles", np.concatenate([e for _, e in plan]) if plan else np.zeros((1, 4), np.int32))
        pass_buf.bind_to_storage_buffer(14)
        state_buf = self._reserve("state", 48 * self.tile * self.tile * max(n_slots, 1))
        state_buf.bind_to_storage_buffer(15)
        self.pixg_buf.bind_to_storage_buffer(3)
        ras_tex = (bin_tex and RASTER_TEXFETCH and fit(pass_buf, "rgba32i") and fit(rec_bufs[-1], "rg32i")
                   and fit(state_buf, "rgba32ui") and fit(self.deriv_buf, "rgba32f") and fit(tex_buf, "r32f")
                   and fit(mat_buf, "rgba32f") and fit(light_buf, "rgba32f"))
        if ras_tex:  # units as in raster.comp
            self._btex["flist"].bind(list_bufs[-1], 7)
            self._btex["map"].bind(self.map_buf, 3)
            self._btex["deriv"].bind(self.deriv_buf, 4)
            self._btex["pixg"].bind(self.pixg_buf, 6)
            self._btex["pass"].bind(pass_buf, 1)
            self._btex["fine"].bind(rec_bufs[-1], 2)
            self._btex["state"].bind(state_buf, 0)
            self._btex["tex"].bind(tex_buf, 12)  # unit 8 is the occlusion cube's (world_gl.OCC_UNIT)
            self._btex["mat"].bind(mat_buf, 10)
            self._btex["light"].bind(light_buf, 11)
        if self.world is not None:
            from toolkit.raster.world_gl import world_bind

            world_bind(self, ras_tex)
        base = 0
        for chunk, ent in plan:  # chunk 0: the clear pass of the empty tiles
            if chunk == 0:
                prog = self._program("raster/raster_clear.comp", {"TILE": self.tile, "NEED_NORMAL": defines["NEED_NORMAL"]})
            else:
                prog = self._program("raster/raster.comp", {**defines, "CHUNK": chunk,
                                                            "TEXFETCH": int(ras_tex), "TEXDATA_FETCH": int(ras_tex),
                                                            **world_defs})
                if world_defs:
                    from toolkit.raster.world_gl import world_uniforms

                    world_uniforms(self, prog)
            _set(prog, "size", (self.W, self.H))
            _set(prog, "tiles_x", self.tiles_x)
            _set(prog, "tile_base", base)
            prog.run(len(ent))
            base += len(ent)
            ctx.memory_barrier()
        shading_ms = 0.0
        if any(m.shading == "phong" for m in scene.materials):
            # the per-pixel reads through buffer textures where the raster passes used them (units as in shade.comp)
            shade_tex = ras_tex and fit(self.out_buf, "rgba32f") and fit(self.nrm_buf, "rgba32f")
            if shade_tex:
                self._btex["prim"].bind(prim_buf, 5)
                self._btex["out"].bind(self.out_buf, 1)
                self._btex["nrm"].bind(self.nrm_buf, 2)
                self._btex["map"].bind(self.map_buf, 3)
                self._btex["mat"].bind(mat_buf, 10)
                self._btex["light"].bind(light_buf, 11)
            shp = self._program("shading/shade.comp", {**{k: defines[k] for k in ("HAS_TRI", "HAS_LINE", "HAS_PARTICLE", "NEED_TEX", "NEED_NORMAL", "NEED_BUMP")},
                                                       "SHADE_FETCH": int(shade_tex),
                                                       **{k: v for k, v in world_defs.items() if k != "OCCLUDE"}})
            if world_defs:
                from toolkit.raster.world_gl import world_uniforms

                world_uniforms(self, shp)
                _set(shp, "size", (self.W, self.H))
            _set(shp, "n_pixels", self.W * self.H)
            _set(shp, "n_lights", len(scene.lights))
            _set(shp, "ambient", tuple(float(a) for a in scene.ambient))
            ctx.finish()  # the raster pass is done: the shading pass is timed on its own
            ts = time.perf_counter()
            shp.run(-(-self.W * self.H // 256))
            ctx.memory_barrier()
            ctx.finish()
            shading_ms = 1e3 * (time.perf_counter() - ts)
        if self.supersample > 1:  # the box filter on the GPU: only the resolved frame is read back
            res_prog = self._program("raster/resolve.comp", {"N": self.supersample})
            self.map_buf.bind_to_storage_buffer(0)
            self.out_buf.bind_to_storage_buffer(1)
            self.res_buf.bind_to_storage_buffer(2)
            _set(res_prog, "size", (self.out_size[1], self.out_size[0]))
            res_prog.run(-(-self.out_size[1] // 16), -(-self.out_size[0] // 16))
            ctx.memory_barrier()
        ctx.finish()
        t3 = time.perf_counter()
        timings = {"setup": 1e3 * (t1 - t0), "upload": 1e3 * (t2 - t1), "gpu": 1e3 * (t3 - t2), "shading": shading_ms}
        timings["setup_only"] = 1e3 * (tb - t0)
        timings["gpu_binning"] = 1e3 * (t_bin - t2)
        timings["coarse_binning"] = 1e3 * (t1 - tb)
        timings["gpu_setup"] = 1e3 * (tb - tg)
        if self.world is not None:
            timings["move"] = t_move  # the world map's tile bounds for this eye (0: the same eye)
        # with GPU-set-up meshes the records are the GPU's (faces in mesh order, then the CPU's
        # primitives): no float64 Primitives to index, only their count
        prims_out = prims if not F else None
        if not readback:
            timings["readback"] = 0.0
            return RasterResult(np.zeros((0, 0, 3)), np.zeros((0, 0)), np.zeros((0, 0)), prims=prims_out, primitives=n_drawn,
                                timings_ms=timings)
        # one download; colour, coverage and depth are views into it (no copies), ids and barycentrics
        # are unpacked when first asked for
        # fresh per frame (results never alias), with 4 KB pages: a fresh 66 MB array in 2 MB pages cost
        # 90-1450 ms of page faults per 1920x1080 frame on the benchmark VM (see small_pages)
        with small_pages():
            out = np.empty(self.out_size + (2, 4), np.float32)
        (self.res_buf if self.supersample > 1 else self.out_buf).read_into(out)
        res = GLRasterResult(color=out[..., 0, :3], coverage=out[..., 0, 3], depth=out[..., 1, 0],
                             fragment=out[..., 1, :], prims=prims_out, timings_ms=timings,
                             primitives=n_drawn)
        res.timings_ms["readback"] = 1e3 * (time.perf_counter() - t3)
        return res

    def release(self) -> None:
        for b in [self.map_buf, self.deriv_buf, self.pixg_buf, self.out_buf, self.nrm_buf, self.corner_buf,
                  *([self.res_buf] if self.res_buf is not None else []),
                  *[lv[("buf", m)] for lv in self.levels for m in CONE_SETS],
                  *self._bufs.values()]:
            b.release()
        if self._frag is not None:
            self._frag.release()
            self._frag = None
        # the compute programs belong to the context (context_programs), not to this rasterizer
        self._bufs.clear()
        self._programs = {}
        if self._gpu_setup is not None:
            self._gpu_setup.release()
            self._gpu_setup = None
        for t in (self._btex or {}).values():
            t.release()
        self._btex = None
        if self.world is not None:
            from toolkit.raster.world_gl import world_release

            world_release(self)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


#: a grown buffer's size is a multiple of this: 3840 = lcm of the record sizes in bytes (4, 8, 16, 48 for
#: lights and pixel states, 80 for materials, 256 for primitives), so a whole buffer still reshapes to records
GROW_BYTES = 3840


def rasterize(ctx, scene, dirs, valid, eye, *, step: str = "pstep", hsr: str = "depth", tile: int | None = None,
              ramp: str = "grad", miter: bool = True, cull_back="auto", supersample: int = 1,
              corners: str = DEFAULT_CORNER_MODEL) -> RasterResult:
    """One-shot :class:`Rasterizer` (uploads the map, renders one frame, releases)."""
    with Rasterizer(ctx, dirs, valid, tile=tile, supersample=supersample) as r:
        return r.render(scene, eye, step, hsr, ramp=ramp, miter=miter, cull_back=cull_back, corners=corners)
