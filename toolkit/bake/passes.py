"""Bake one projector: trace every pixel and hold / write / read its passes.

Passes of one projector (float32 EXR, arrays ``(H, W)``, row 0 = top of the picture):

- ``world_position.exr``: R, G, B = S (x, y, z world metres), A = hit (0/1)
- ``surface_normal.exr``: R, G, B = lit-side unit normal at S, A = hit
- ``mirror_normal.exr`` (projectors with a mirror): R, G, B = mirror normal at the first bounce,
  PX, PY, PZ = mirror point, A = mirror-bounds mask (the bounce is on the usable cap)
- ``path_length.exr``: L = projector -> mirror -> S path length (metres), C = incidence cosine at S
  (only with the ``incidence`` effect), A = hit
- ``surface_id.exr``: id = venue surface index + 1 (0 = nothing), status = ``STATUS_*`` code

Every masked pixel holds 0. ``manifest.json`` (written last, see ``toolkit.bake.cache``) lists them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from toolkit.counters import COUNTERS
from toolkit.bake.rays import LensRays, lens_rays, rays_to_world
from toolkit.bake.raycast import (STATUS_HIT, STATUS_NAMES, STATUS_NO_MIRROR, TraceScene, trace)
from toolkit.io import read_exr, write_exr
from toolkit.projection.maps import PARALLEL_ITEMS, thread_count

PASS_FILES = {
    "world_position": "world_position.exr",
    "surface_normal": "surface_normal.exr",
    "mirror_normal": "mirror_normal.exr",
    "path_length": "path_length.exr",
    "surface_id": "surface_id.exr",
}


@dataclass
class ProjectorBake:
    """Baked passes of one projector (float64 in memory; masked pixels are 0).

    world_position, surface_normal : (H, W, 3) float64
    hit : (H, W) bool
    path_length : (H, W) float64 metres; cos_incidence : (H, W) float64 or None (no ``incidence``)
    surface_id : (H, W) int32, venue surface index, -1 = nothing
    status : (H, W) int8 ``STATUS_*``
    mirror_point, mirror_normal : (H, W, 3) float64 or None; mirror_ok : (H, W) bool or None
    projector_position : (3,) float64 (the lens' nominal centre, world)
    """

    name: str
    resolution: tuple[int, int]
    world_position: np.ndarray
    surface_normal: np.ndarray
    hit: np.ndarray
    path_length: np.ndarray
    cos_incidence: np.ndarray | None
    surface_id: np.ndarray
    status: np.ndarray
    projector_position: np.ndarray
    mirror_point: np.ndarray | None = None
    mirror_normal: np.ndarray | None = None
    mirror_ok: np.ndarray | None = None
    warnings: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def has_mirror(self) -> bool:
        return self.mirror_normal is not None

    def stats(self) -> dict:
        """``hit_pct``, ``mirror_pct`` (None without mirror), ``min/max_path_m``, per-status counts."""
        n = self.hit.size
        lengths = self.path_length[self.hit]
        counts = np.bincount(self.status.reshape(-1).astype(np.int64), minlength=len(STATUS_NAMES))
        return {
            "hit_pct": 100.0 * float(self.hit.sum()) / n,
            "mirror_pct": (100.0 * float(self.mirror_ok.sum()) / n) if self.mirror_ok is not None else None,
            "min_path_m": float(lengths.min()) if lengths.size else None,
            "max_path_m": float(lengths.max()) if lengths.size else None,
            "status": {STATUS_NAMES[k]: int(counts[k]) for k in STATUS_NAMES},
        }

    def passes(self) -> list[str]:
        names = ["world_position", "surface_normal"]
        if self.has_mirror:
            names.append("mirror_normal")
        return names + ["path_length", "surface_id"]


# rays traced at once: a 1920x1080 projector is at most one chunk (one Embree cast per bounce for all
# its pixels, ~1.5 GB at the peak); larger pictures are split to bound the memory
CHUNK_RAYS = 1 << 21
# from this many rays on, the rays are split in one part per core (at least), traced on threads: the
# trace is numpy on whole arrays (which runs without the GIL) around Embree's casts (threaded on their
# own), so the parts overlap; every ray is traced on its own, so the result is the same to the bit
PARALLEL_RAYS = PARALLEL_ITEMS


def _trace_chunked(scene, o, d, v, *, max_bounces, require_mirror, progress=None):
    from concurrent.futures import ThreadPoolExecutor, as_completed

    n = o.shape[0]
    workers = min(thread_count(), 8) if n >= PARALLEL_RAYS else 1
    # as many parts as cores, or more: the `workers` parts traced at once hold CHUNK_RAYS rays at
    # most together (the memory peak of one serial chunk)
    count = max(workers, -(-n // max(1, CHUNK_RAYS // workers)))
    bounds = np.linspace(0, n, count + 1).astype(np.int64)
    spans = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]

    def one(span):
        a, b = span
        return trace(scene, o[a:b], d[a:b], max_bounces=max_bounces, require_mirror=require_mirror, valid=v[a:b])

    if len(spans) <= 1 or workers == 1:
        parts = []
        for span in spans or [(0, n)]:
            parts.append(one(span))
            if progress is not None:
                progress(span[1] / n if n else 1.0)
    else:
        scene.prepare()  # the Embree scenes built once, before the threads share them
        done = 0
        parts = [None] * len(spans)
        with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="vstk-trace") as pool:
            futures = {pool.submit(one, span): i for i, span in enumerate(spans)}
            for fut in as_completed(futures):
                i = futures[fut]
                parts[i] = fut.result()
                done += spans[i][1] - spans[i][0]
                if progress is not None:
                    progress(done / n)
    if len(parts) == 1:
        return parts[0]
    return type(parts[0])(*(np.concatenate(field_parts, axis=0) for field_parts in zip(*parts)))


def bake_rays(scene: TraceScene, world_from_projector, rays: LensRays, *, name: str = "projector",
              require_mirror: bool = False, with_incidence: bool = True, max_bounces: int = 4,
              progress=None) -> ProjectorBake:
    """Trace precomputed lens rays; the timing-friendly core of :func:`bake_projector`.

    ``progress(fraction)`` is called after each part of the rays (at most :data:`CHUNK_RAYS` each;
    from :data:`PARALLEL_RAYS` rays on, one part or more per core, traced on threads).
    """
    t0 = time.perf_counter()
    height, width = rays.valid.shape
    o, d, v = rays_to_world(world_from_projector, rays)
    res = _trace_chunked(scene, o, d, v, max_bounces=max_bounces, require_mirror=require_mirror, progress=progress)
    bake = bake_from_trace(res, (width, height), world_from_projector, name=name, require_mirror=require_mirror,
                           with_incidence=with_incidence, lens_valid=rays.valid)
    bake.seconds = time.perf_counter() - t0
    return bake


def bake_from_trace(res, size, world_from_projector, *, name: str, require_mirror: bool, with_incidence: bool,
                    lens_valid=None) -> ProjectorBake:
    """A :class:`ProjectorBake` from the flattened per-ray :class:`~toolkit.bake.raycast.TraceResult`
    of a ``size = (width, height)`` projector (the numpy tracer's or the GPU tracer's), with its warnings."""
    width, height = size
    shape2 = (height, width)
    hit = (res.status == STATUS_HIT).reshape(shape2)
    bake = ProjectorBake(
        name=name,
        resolution=(width, height),
        world_position=res.position.reshape(shape2 + (3,)),
        surface_normal=res.normal.reshape(shape2 + (3,)),
        hit=hit,
        path_length=res.path_length.reshape(shape2),
        cos_incidence=res.cos_incidence.reshape(shape2) if with_incidence else None,
        surface_id=res.surface_index.reshape(shape2),
        status=res.status.reshape(shape2),
        projector_position=np.asarray(world_from_projector, dtype=np.float64)[:3, 3].copy(),
    )
    if with_incidence:
        COUNTERS["incidence"] += 1
    if require_mirror:
        COUNTERS["mirror"] += 1
        bake.mirror_point = res.mirror_point.reshape(shape2 + (3,))
        bake.mirror_normal = res.mirror_normal.reshape(shape2 + (3,))
        bake.mirror_ok = res.mirror_ok.reshape(shape2)
        if not bake.mirror_ok.any():
            if (bake.status == STATUS_NO_MIRROR).any() or (lens_valid is not None and not lens_valid.any()):
                bake.warnings.append(
                    f"projector {name!r}: no pixel reaches its mirror on the usable cap "
                    "(is the mirror behind the projector or out of its view?)")
    if not hit.any():
        bake.warnings.append(f"projector {name!r} lights no surface: every pixel is masked "
                             f"({_status_summary(bake)}); check its pose and lens")
    back = int((bake.status == 4).sum())
    if back > 0.05 * bake.status.size:
        bake.warnings.append(
            f"projector {name!r}: {100.0 * back / bake.status.size:.1f}% of its pixels reach the back side of "
            "a surface (flipped normals, or a projector behind the screen?)")
    COUNTERS[f"bake:{name}"] += 1
    return bake


def _status_summary(bake: ProjectorBake) -> str:
    st = bake.stats()["status"]
    return ", ".join(f"{k} {v}" for k, v in st.items() if v)


def bake_projector(venue, projector, *, scene: TraceScene | None = None, geometry: str = "exact",
                   max_bounces: int = 4, progress=None, tracer=None) -> ProjectorBake:
    """Bake one venue projector (rays through its lens, mirror bounces, the surface hit).

    Parameters
    ----------
    venue : toolkit.venue.Venue
    projector : a ``venue.projectors`` entry (or its name)
    scene : TraceScene, optional
        Reuse a scene built by :func:`toolkit.bake.scene.build_trace_scene` (benchmarks time the bake
        without the scene build by passing it).
    geometry : "exact" | "mesh"
    progress : callable(fraction), optional
    tracer : toolkit.bake.gl_trace.GLTracer, optional
        Trace on the GPU (float32, the analytic scene the tracer was built for) instead of numpy.
    """
    from toolkit.bake.scene import build_trace_scene

    if isinstance(projector, str):
        projector = _projector_by_name(venue, projector)
    effects = set(venue.effects)
    require_mirror = projector.mirror is not None and "mirror" in effects
    if tracer is not None:
        return _bake_gl(tracer, projector, effects, require_mirror, max_bounces, progress)
    if scene is None:
        scene = build_trace_scene(venue, geometry=geometry)
    rays = lens_rays(projector.lens, tuple(projector.resolution), effects)
    return bake_rays(scene, projector.world_from_projector(), rays, name=projector.name,
                     require_mirror=require_mirror, with_incidence="incidence" in effects,
                     max_bounces=max_bounces, progress=progress)


def _bake_gl(tracer, projector, effects, require_mirror, max_bounces, progress) -> ProjectorBake:
    """The GPU bake of one projector: an ideal pinhole's rays are formed in the shader, any other
    lens' rays come from the (memoized) float64 numpy lens code."""
    from toolkit.bake.rays import cached_lens_rays, shader_pinhole

    t0 = time.perf_counter()
    size = tuple(int(x) for x in projector.resolution)
    lens = projector.lens
    if shader_pinhole(lens, effects):
        rays, kw = None, {"camera_matrix": lens.camera_matrix(size)}
    else:
        rays = cached_lens_rays(lens, size, effects)
        kw = {"rays": rays}
    m = projector.world_from_projector()
    res = tracer.trace(m, size, max_bounces=max_bounces, require_mirror=require_mirror, **kw)
    if progress is not None:
        progress(1.0)
    bake = bake_from_trace(res, size, m, name=projector.name, require_mirror=require_mirror,
                           with_incidence="incidence" in effects, lens_valid=None if rays is None else rays.valid)
    bake.seconds = time.perf_counter() - t0
    return bake


def _projector_by_name(venue, name: str):
    for p in venue.projectors:
        if p.name == name:
            return p
    from toolkit.errors import InputError

    raise InputError(f"no projector named {name!r} (allowed: {', '.join(p.name for p in venue.projectors)})")


# ----------------------------------------------------------------------------------------------
# files

def _f32(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float32)


def pass_channels(bake: ProjectorBake) -> dict[str, dict[str, np.ndarray]]:
    """``{pass name: {channel: (H, W) float32}}`` for every pass the bake holds."""
    a = _f32(bake.hit)
    wp, sn = bake.world_position, bake.surface_normal
    out = {
        "world_position": {"R": wp[..., 0], "G": wp[..., 1], "B": wp[..., 2], "A": a},
        "surface_normal": {"R": sn[..., 0], "G": sn[..., 1], "B": sn[..., 2], "A": a},
    }
    if bake.has_mirror:
        mn, mp = bake.mirror_normal, bake.mirror_point
        out["mirror_normal"] = {"R": mn[..., 0], "G": mn[..., 1], "B": mn[..., 2], "A": _f32(bake.mirror_ok),
                                "PX": mp[..., 0], "PY": mp[..., 1], "PZ": mp[..., 2]}
    pl = {"L": bake.path_length, "A": a}
    if bake.cos_incidence is not None:
        pl["C"] = bake.cos_incidence
    out["path_length"] = pl
    out["surface_id"] = {"id": _f32(bake.surface_id + 1), "status": _f32(bake.status)}
    return {k: {c: _f32(v) for c, v in chans.items()} for k, chans in out.items()}


def write_pass_files(bake: ProjectorBake, out_dir, attributes: dict | None = None,
                     before_each=None) -> dict[str, Path]:
    """Write every pass atomically into ``out_dir``; returns ``{pass: path}`` (no manifest).
    ``before_each(name)``: called before each file (a background writer's cancel check)."""
    out_dir = Path(out_dir)
    paths = {}
    for name, chans in pass_channels(bake).items():
        if before_each is not None:
            before_each(name)
        path = out_dir / PASS_FILES[name]
        write_exr(path, chans, attributes={"vstk.pass": name, **(attributes or {})})
        paths[name] = path
    return paths


def read_pass_files(proj_dir, name: str | None = None) -> ProjectorBake:
    """Read the passes of one projector folder back into a :class:`ProjectorBake` (float64)."""
    proj_dir = Path(proj_dir)
    wp = read_exr(proj_dir / PASS_FILES["world_position"])
    sn = read_exr(proj_dir / PASS_FILES["surface_normal"])
    pl = read_exr(proj_dir / PASS_FILES["path_length"])
    sid = read_exr(proj_dir / PASS_FILES["surface_id"])
    hit = wp["A"] > 0.5
    f64 = lambda x: np.asarray(x, dtype=np.float64)  # noqa: E731
    bake = ProjectorBake(
        name=name or proj_dir.name,
        resolution=(hit.shape[1], hit.shape[0]),
        world_position=np.stack([f64(wp[c]) for c in "RGB"], axis=-1),
        surface_normal=np.stack([f64(sn[c]) for c in "RGB"], axis=-1),
        hit=hit,
        path_length=f64(pl["L"]),
        cos_incidence=f64(pl["C"]) if "C" in pl else None,
        surface_id=np.rint(sid["id"]).astype(np.int32) - 1,
        status=np.rint(sid["status"]).astype(np.int8),
        projector_position=np.zeros(3),
    )
    mpath = proj_dir / PASS_FILES["mirror_normal"]
    if mpath.is_file():
        mn = read_exr(mpath)
        bake.mirror_normal = np.stack([f64(mn[c]) for c in "RGB"], axis=-1)
        bake.mirror_point = np.stack([f64(mn[c]) for c in ("PX", "PY", "PZ")], axis=-1)
        bake.mirror_ok = mn["A"] > 0.5
    return bake
