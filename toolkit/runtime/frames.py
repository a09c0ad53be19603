"""Projector frames: content rasterized straight into each projector's viewer map, then compensated.

Data flow for one viewer position ``eye`` (the live path, ``VenueRenderer(path="gpu")``; docs/live-path.md)::

    bake (cached)  ->  once: WorldMap per projector (surface points relative to the venue origin, tile
                       bounds), brightness x blend gain (compute_maps), the occlusion decision
                   ->  per move: tile bounds for the eye (O(tiles)); the eye's depth cube where surfaces
                       can hide each other
                   ->  per frame: Rasterizer per projector (the raster pass forms normalize(S - O))
                   ->  compensation pass (gain, gamma, dithered 8/10/16 bits) -> GPUFrame (textures)
                   ->  on request: read back through pixel buffers -> PNG / EXR

``path="maps"`` keeps the numpy reference path (``compute_maps`` per move, ``Rasterizer.set_map``,
:func:`compensate`). The GL context is passed in; :meth:`VenueRenderer.close` releases everything.
:func:`compensate` and :func:`quantize` are the numpy references of the GPU compensation.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from toolkit.errors import InputError
from toolkit.gl.sync import finish as gl_finish


@dataclasses.dataclass
class ProjectorFrame:
    """One projector's output for one frame.

    linear : (H, W, 3) float32, compensated linear light in [0, 1]
    signal : (H, W, 3) float32, ``linear ** (1 / gamma)``: what is sent to the projector
    coverage : (H, W) float32, content coverage in the map
    """

    name: str
    linear: np.ndarray
    signal: np.ndarray
    coverage: np.ndarray
    gamma: float
    timings_ms: dict


def compensate(color: np.ndarray, valid: np.ndarray, brightness: np.ndarray | None,
               blend_weight: np.ndarray | None, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """Apply the brightness mask and blend weight (linear light), then the projector's gamma.

    Parameters
    ----------
    color : (H, W, 3) linear RGB, premultiplied by coverage
    valid : (H, W) bool, pixels whose map is valid (others are black)
    brightness, blend_weight : (H, W) or None (None = the effect is not declared)
    gamma : float, the projector's signal exponent

    Returns
    -------
    linear, signal : (H, W, 3) float32 in [0, 1]
    """
    lin = compensated_linear(clean_linear(color), valid, brightness, blend_weight)
    return lin.astype(np.float32), np.power(lin, 1.0 / gamma).astype(np.float32)


def clean_linear(color: np.ndarray) -> np.ndarray:
    """``color`` as float64 in [0, 1], non-finite values 0 (what :func:`compensated_linear` takes)."""
    return np.clip(np.nan_to_num(np.asarray(color, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)


def compensated_linear(lin: np.ndarray, valid: np.ndarray, brightness: np.ndarray | None,
                       blend_weight: np.ndarray | None) -> np.ndarray:
    """The linear light of :func:`compensate` (float64) from :func:`clean_linear` colours, without the
    gamma (the preview needs no signal, and lights one frame both raw and compensated)."""
    gain = valid.astype(np.float64)
    if brightness is not None:
        gain = gain * np.clip(brightness, 0.0, 1.0)
    if blend_weight is not None:
        gain = gain * np.clip(blend_weight, 0.0, 1.0)
    return lin * gain[..., None]


def _hash32(x: np.ndarray) -> np.ndarray:
    """The "lowbias32" integer hash on uint32 (the twin of ``vstk_hash`` in ``shaders/runtime/compensate.glsl``)."""
    x = np.asarray(x, dtype=np.uint32).copy()
    with np.errstate(over="ignore"):
        x ^= x >> np.uint32(16)
        x *= np.uint32(0x7FEB352D)
        x ^= x >> np.uint32(15)
        x *= np.uint32(0x846CA68B)
        x ^= x >> np.uint32(16)
    return x


def dither_noise(shape: tuple[int, int], frame: int = 0) -> np.ndarray:
    """``(H, W, 3) float64`` in [0, 1): the dither of frame ``frame`` (a hash of pixel, frame, channel;
    the twin of ``vstk_dither``), multiples of 2^-24."""
    h, w = shape
    y, x = np.meshgrid(np.arange(h, dtype=np.uint32), np.arange(w, dtype=np.uint32), indexing="ij")
    out = np.empty((h, w, 3))
    with np.errstate(over="ignore"):
        for c in range(3):
            k = _hash32(np.uint32((3 * int(frame) + c) & 0xFFFFFFFF))
            hv = _hash32(x + _hash32(y + k))
            out[..., c] = (hv >> np.uint32(8)).astype(np.float64) / 16777216.0
    return out


def quantize(signal: np.ndarray, bits: int, *, frame: int = 0, dither: bool = True) -> np.ndarray:
    """Signal ``(H, W, 3)`` in [0, 1] to integer codes ``min(floor(s (2^bits - 1) + u), 2^bits - 1)``,
    ``u`` = :func:`dither_noise` (or 0.5: rounding). uint8 for 8 bits, uint16 for 10 and 16.

    The numpy reference of the GPU quantization (``shaders/runtime/compensate.glsl``).
    """
    if bits not in (8, 10, 16):
        raise InputError(f"bits {bits} (allowed: 8, 10, 16)")
    s = np.clip(np.nan_to_num(np.asarray(signal, dtype=np.float64)), 0.0, 1.0)
    m = float((1 << bits) - 1)
    u = dither_noise(s.shape[:2], frame) if dither else 0.5
    return np.minimum(np.floor(s * m + u), m).astype(np.uint8 if bits == 8 else np.uint16)


class LiveProjectorMaps:
    """One projector's maps of a GPU-path frame: ``brightness``, ``blend``, ``blend_weight`` (computed once,
    eye-independent) and ``dirs``/``valid`` of this frame's eye, computed in numpy on first access only
    (no occlusion; the frame itself used the GPU's). The fields of :class:`toolkit.maps.compute.ProjectorMaps`."""

    def __init__(self, static, world, eye):
        self.name = static.name
        self.brightness, self.blend, self.blend_weight = static.brightness, static.blend, static.blend_weight
        self._world, self._eye, self._map = world, eye, None

    def _get(self):
        if self._map is None:
            self._map = self._world.directions(self._eye)
        return self._map

    @property
    def dirs(self) -> np.ndarray:
        return self._get()[0]

    @property
    def valid(self) -> np.ndarray:
        return self._get()[1]


@dataclasses.dataclass
class LiveMaps:
    """What :meth:`VenueRenderer.render` returns besides the frames on the GPU path: per projector a
    :class:`LiveProjectorMaps` (``brightness``, ``blend``, ``blend_weight`` computed once; ``dirs``,
    ``valid`` of this eye computed in numpy on first access),
    ``skipped`` (output -> reason; ``occlusion`` included where the pass did not run for this eye) and
    ``warnings`` (the eye outside a dome). ``directions(name)`` computes that projector's viewer map
    in numpy on request (not per move)."""

    eye: np.ndarray
    projectors: list
    skipped: dict
    warnings: list
    _renderer: object = None

    def directions(self, name: str):
        """``(dirs (H, W, 3), valid (H, W))`` float64 of projector ``name`` for this eye (numpy; no occlusion)."""
        return self._renderer._views[name].world.directions(self.eye)


PATHS = ("gpu", "maps")


class VenueRenderer:
    """Render content for every projector of a baked venue, kept between renders (a context manager).

    Parameters
    ----------
    ctx : moderngl.Context
    venue : toolkit.venue.Venue
    bakes : toolkit.bake.cache.BakeResult (or a list of ProjectorBake in venue order)
    step, hsr, tile : the rasterizer's settings
    path : "gpu" (default) | "maps"
        ``gpu``: the live path. Each projector's rasterizer reads its baked world-position pass
        (:class:`toolkit.raster.map_input.WorldMap`, relative to one venue origin) and forms the
        directions itself, a move recomputes only the tile bounds (O(tiles)) and, where surfaces can
        hide each other (:func:`toolkit.maps.eye_depth.occlusion_reason`), the eye's depth cube; the
        compensation runs on the GPU (:class:`toolkit.runtime.gpu_frames.CompensationPass`) and the
        frames stay there (:class:`~toolkit.runtime.gpu_frames.GPUFrame`). Brightness and blend are
        computed once, here. ``maps``: the reference path of before (``compute_maps`` in numpy per
        move, the CPU ray cast for occlusion, ``Rasterizer.set_map``, numpy ``compensate``).
    bits : 8, 10 or 16 -- the signal's quantization on the GPU path (dithered where ``dither``)
    occlusion : bool -- mask points the eye cannot see (both paths)
    occlusion_size : int -- texels a face edge of the eye's depth cube
    linear : bool -- GPU path: keep each frame's linear texture (default); False compensates the signal
        only (the live loop: outputs show the signal; 16 bytes a pixel fewer written), and the frames'
        ``linear`` / ``coverage`` then raise
    """

    def __init__(self, ctx, venue, bakes, *, step: str | None = None, hsr: str = "depth", tile: int | None = None,
                 path: str = "gpu", bits: int = 16, dither: bool = True, occlusion: bool = True,
                 occlusion_size: int | None = None, linear: bool = True):
        from toolkit.raster import steps as _defaults

        step = _defaults.DEFAULT_STEP if step is None else step  # None: the benchmark's fastest
        tile = _defaults.DEFAULT_TILE if tile is None else tile
        if path not in PATHS:
            raise InputError(f"VenueRenderer path {path!r} (allowed: {', '.join(PATHS)})")
        if bits not in (8, 10, 16):
            raise InputError(f"bits {bits} (allowed: 8, 10, 16)")
        self.ctx, self.venue, self.bakes = ctx, venue, bakes
        self.step, self.hsr, self.tile, self.path = step, hsr, tile, path
        self.bits, self.dither, self.occlusion = bits, dither, bool(occlusion)
        self.linear = bool(linear)
        self._gamma = {p.name: float(p.brightness.gamma) for p in venue.projectors}
        self._rasterizers: dict = {}
        self._views: dict = {}
        self._trace_scene = None
        self._depth = None
        self._maps = None  # reference path: (eye, maps) of the last render
        self._map_of: dict = {}  # reference path: projector -> the ProjectorMaps its rasterizer holds
        self.frames_rendered = 0
        if path == "gpu":
            self._build_gpu(occlusion_size)

    # -- the GPU path -----------------------------------------------------------------------------------
    def _build_gpu(self, occlusion_size) -> None:
        from toolkit.maps.compute import _bake_list, compute_maps
        from toolkit.maps.eye_depth import FACE_SIZE, ConvexTest
        from toolkit.raster import Rasterizer
        from toolkit.raster.map_input import WorldMap, venue_origin
        from toolkit.runtime.gpu_frames import CompensationPass

        blist = _bake_list(self.bakes)
        self.origin = venue_origin([b.world_position for b in blist], [b.hit for b in blist])
        # the eye-independent maps (brightness with one normalizer for all projectors, blend), once
        static = compute_maps(self.venue, self.bakes, self.venue.viewer.position, occlusion=False)
        self._static = static
        self._convex = ConvexTest(self.venue) if self.occlusion else None
        self._occlusion_size = int(occlusion_size or FACE_SIZE)
        for b, pm in zip(blist, static.projectors):
            wm = WorldMap.from_bake(b, self.origin)
            rast = Rasterizer(self.ctx, tile=self.tile, world=wm)
            gain = None
            if pm.brightness is not None or pm.blend_weight is not None:
                gain = np.ones(b.hit.shape)
                if pm.brightness is not None:
                    gain = gain * np.clip(pm.brightness, 0.0, 1.0)
                if pm.blend_weight is not None:
                    gain = gain * np.clip(pm.blend_weight, 0.0, 1.0)
            comp = CompensationPass(self.ctx, (b.hit.shape[1], b.hit.shape[0]), gain,
                                    gamma=self._gamma.get(b.name, 2.2), bits=self.bits, dither=self.dither,
                                    valid=b.hit,  # only the lit tiles are drawn: the rest is 0, as in compensate()
                                    linear=self.linear)
            self._views[b.name] = _View(b.name, wm, rast, comp, pm)

    def views(self) -> list:
        """``[(projector name, WorldMap, CompensationPass)]`` of the GPU path, in venue order: what a
        content pass that is not the rasterizer (2D media, :meth:`toolkit.runtime.media.MediaContent.render_gpu`)
        needs to render straight into each projector's compensation."""
        if self.path != "gpu":
            raise InputError("VenueRenderer.views(): the GPU path only (path='gpu')")
        return [(v.name, v.world, v.comp) for v in self._views.values()]

    def occlusion_needed(self, eye) -> str | None:
        """None where the occlusion pass runs for ``eye``, else why not."""
        if not self.occlusion:
            return "occlusion off"
        if self._convex is not None and self._convex.eye_inside(eye):
            return self._convex.reason
        return None

    def _update_occlusion(self, eye) -> tuple[float, str | None]:
        import time

        t0 = time.perf_counter()
        reason = self.occlusion_needed(eye)
        if reason is None:
            if self._depth is None:
                from toolkit.maps.eye_depth import EyeDepthPass

                self._depth = EyeDepthPass.from_venue(self.ctx, self.venue, self.origin, n=self._occlusion_size)
            if self._depth.eye is None or not np.array_equal(self._depth.eye, eye - self.origin):
                self._depth.update(eye)
                gl_finish(self.ctx)  # the depth cube done: its time is its own
            self._depth.active = True
        elif self._depth is not None:
            self._depth.active = False
        for v in self._views.values():
            v.rast.occlusion = self._depth
        return 1e3 * (time.perf_counter() - t0), reason

    def _render_gpu(self, scene, eye, download: bool, only=None, frame_index=None):
        import time

        from toolkit.maps.compute import viewer_outside_messages
        from toolkit.maps.viewer import _eye

        eye = _eye(eye)
        t_occ, reason = self._update_occlusion(eye)
        frames = []
        for v in self._views.values():
            if only is not None and v.name not in only:
                continue
            t1 = time.perf_counter()
            res = v.rast.render(scene, eye, step=self.step, hsr=self.hsr, readback=False)
            t2 = time.perf_counter()
            timings = {"occlusion (all projectors)": t_occ, "move": res.timings_ms.get("move", 0.0),
                       "raster": 1e3 * (t2 - t1) - res.timings_ms.get("move", 0.0),
                       **{f"raster.{k}": x for k, x in res.timings_ms.items()}}
            frame = v.comp.run(v.rast.out_buf, v.name, timings, dither_frame=frame_index)
            gl_finish(self.ctx)  # (without the GIL: the tracker reader runs meanwhile)
            t3 = time.perf_counter()
            timings["compensate"] = 1e3 * (t3 - t2)
            if download:
                frame.start_download()  # queued now; mapped when its arrays are first read
            frame.timings_ms.update(timings)
            frames.append(frame)
        skipped = dict(self._static.skipped)
        if reason is not None:
            skipped["occlusion"] = reason
        maps = LiveMaps(eye=eye, projectors=[LiveProjectorMaps(v.maps, v.world, eye) for v in self._views.values()],
                        skipped=skipped,
                        warnings=viewer_outside_messages(self.venue, eye), _renderer=self)
        return frames, maps

    # -- both -------------------------------------------------------------------------------------------
    def close(self) -> None:
        """Release the GL objects (rasterizers, compensation passes, the depth cube)."""
        for r in self._rasterizers.values():
            r.release()
        self._rasterizers.clear()
        self._map_of.clear()
        self._maps = None
        for v in self._views.values():
            v.rast.release()
            v.comp.release()
        self._views.clear()
        if self._depth is not None:
            self._depth.release()
            self._depth = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def render(self, scene, eye, *, download: bool = False, only=None,
               frame_index: int | None = None) -> tuple[list, object]:
        """Frames of ``scene`` for a viewer at ``eye (3,)`` world metres; returns ``(frames, maps)``.

        GPU path: ``frames`` are :class:`toolkit.runtime.gpu_frames.GPUFrame` (textures; ``.linear``,
        ``.signal``, ``.coverage`` download on first access; ``download=True`` queues the copies into
        pixel buffers right after each projector's passes), ``maps`` a :class:`LiveMaps`. ``maps`` path:
        :class:`ProjectorFrame` (numpy) and the ``compute_maps`` result. ``frame.timings_ms``: the stages
        in ms (``move``: the tile bounds for a new eye, ``occlusion (all projectors)``: the eye's depth
        cube, ``raster``, ``compensate``; ``raster.*``: the rasterizer's own).

        ``only``: projector names to render (the brightness masks of all still share one normalizer);
        the frames list then holds just those. ``frame_index`` seeds the GPU path's dither (default:
        the count of frames rendered): a pre-rendered sequence passes its frame number, so a frame's
        bits do not depend on the worker that rendered it.
        """
        self.frames_rendered += 1
        if self.path == "gpu":
            return self._render_gpu(scene, eye, download, only, frame_index)
        return self._render_maps(scene, eye, only)

    # -- the reference path (numpy maps per move) -------------------------------------------------------
    def _render_maps(self, scene, eye, only=None):
        import time

        from toolkit.maps.compute import compute_maps
        from toolkit.raster import Rasterizer

        t0 = time.perf_counter()
        if self.occlusion and self._trace_scene is None:  # built once, not per move
            from toolkit.bake.scene import build_trace_scene

            self._trace_scene = build_trace_scene(self.venue, with_mirrors=False)
        key = tuple(float(x) for x in np.asarray(eye, dtype=np.float64).reshape(3))
        if self._maps is not None and self._maps[0] == key:
            maps = self._maps[1]  # the eye did not move: the maps (and each rasterizer's map) stand
        else:
            maps = compute_maps(self.venue, self.bakes, eye, occlusion=self.occlusion, scene=self._trace_scene)
            self._maps = (key, maps)
        t_maps = 1e3 * (time.perf_counter() - t0)
        frames = []
        for pm in maps.projectors:
            if only is not None and pm.name not in only:
                continue
            t1 = time.perf_counter()
            rast = self._rasterizers.get(pm.name)
            if rast is not None and self._map_of.get(pm.name) is pm:
                pass
            elif rast is not None and rast.valid is not None and rast.valid.shape == pm.valid.shape:
                rast.set_map(pm.dirs, pm.valid)
            else:
                if rast is not None:
                    rast.release()
                rast = self._rasterizers[pm.name] = Rasterizer(self.ctx, pm.dirs, pm.valid, tile=self.tile)
            self._map_of[pm.name] = pm
            res = rast.render(scene, maps.eye, step=self.step, hsr=self.hsr)
            t2 = time.perf_counter()
            gamma = self._gamma.get(pm.name, 2.2)
            lin, sig = compensate(res.color, pm.valid, pm.brightness, pm.blend_weight, gamma)
            t3 = time.perf_counter()
            frames.append(ProjectorFrame(pm.name, lin, sig, res.coverage.astype(np.float32), gamma, {
                "maps (all projectors)": t_maps, "raster": 1e3 * (t2 - t1), "compensate": 1e3 * (t3 - t2),
                **{f"raster.{k}": v for k, v in res.timings_ms.items()},
            }))
        return frames, maps


@dataclasses.dataclass
class _View:
    name: str
    world: object
    rast: object
    comp: object
    maps: object


def write_frames(frames: list[ProjectorFrame], out_dir, *, bits: int = 8, exr: bool = True) -> list[Path]:
    """Write ``DIR/<projector>/frame.png`` (signal, 8 or 16 bit) and ``frame.exr`` (linear RGB + coverage A)."""
    from toolkit.io import write_exr, write_image

    if bits not in (8, 16):
        raise InputError(f"--bits {bits} (allowed: 8, 16)")
    out_dir = Path(out_dir)
    written = []
    for f in frames:
        d = out_dir / f.name
        png = d / "frame.png"
        write_image(png, f.signal, bits=bits)
        written.append(png)
        if exr:
            p = d / "frame.exr"
            write_exr(p, {"R": f.linear[..., 0], "G": f.linear[..., 1], "B": f.linear[..., 2], "A": f.coverage},
                      attributes={"vstk.gamma": f.gamma, "vstk.colorspace": "linear"})
            written.append(p)
    return written
