"""Everything a venue preview shows, computed once: bake -> maps -> frames -> light on the surfaces
-> the audience's view against the intent -> quality figures.

Only the active effects (:mod:`toolkit.preview.effects`) are computed. The light is carried through
the *baked* passes (``toolkit.preview.light``): surface points are found in each projector's picture
through its world-position pass, so occlusion, mirrors and lens come from the bake.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from toolkit.errors import InputError
from toolkit.preview import light as L
from toolkit.preview.effects import resolve_effects, with_effects
from toolkit.preview.quality import ACUITY_PX_PER_DEG, pixel_quality, robust_uniformity, summarize, uniformity

VIEW_SIZE = (320, 320)
SURFACE_VERTICES = 60000


@dataclass
class SurfaceSamples:
    """Dense samples of the venue's surfaces (the vertices of subdivided surface meshes)."""

    meshes: list            # per surface: (vertices (v, 3), faces (f, 3)), world metres
    names: list
    offsets: list           # first vertex of each surface in the stacked arrays
    points: np.ndarray      # (n, 3)
    normals: np.ndarray     # (n, 3) audience-side unit normals
    surface_id: np.ndarray  # (n,) venue surface index


@dataclass
class Preview:
    venue: object                 # the venue as simulated (effects = the active venue-level ones)
    active: frozenset
    eye: np.ndarray
    scale: float
    bakes: list
    maps: object
    lights: list
    frames_raw: list              # per projector (H, W, 3) linear, compensation off
    frames_comp: list             # compensation on
    quality: list                 # per projector dict of (H, W) maps (toolkit.preview.quality)
    surfaces: SurfaceSamples
    surface: dict                 # per-vertex arrays: light_comp, light_raw, white_raw, white_comp, count, ...
    audience: dict                # view dirs, sim_comp, sim_raw, direct, mask, errors
    table: dict
    warnings: list = field(default_factory=list)
    timings_s: dict = field(default_factory=dict)
    gl_renderer: str = ""
    rebaked: list = field(default_factory=list)  # projectors baked by this run (the others: cache)


def check_viewer_inside(venue, eye) -> None:
    """InputError when the eye is outside a dome / sphere surface or outside the venue's bounds (the
    box around its surfaces and projectors, padded by 5% of its size + 0.5 m)."""
    from toolkit.maps.compute import viewer_outside_messages
    from toolkit.venue.geometry import surface_mesh

    msgs = viewer_outside_messages(venue, eye)
    if msgs:
        raise InputError(f"--viewer: {msgs[0]} (allowed: a position inside the venue)")
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for s in venue.surfaces:
        v = np.asarray(surface_mesh(s, venue.base_dir).vertices)
        lo, hi = np.minimum(lo, v.min(0)), np.maximum(hi, v.max(0))
    for p in venue.projectors:  # an open venue (a facade): the audience stands among the projectors
        lo, hi = np.minimum(lo, p.position), np.maximum(hi, p.position)
    pad = 0.05 * float(np.max(hi - lo)) + 0.5
    if np.any(eye < lo - pad) or np.any(eye > hi + pad):
        box = ", ".join(f"{a:.2f}..{b:.2f}" for a, b in zip(lo - pad, hi + pad))
        raise InputError(f"--viewer {','.join(f'{x:g}' for x in eye)}: outside the venue "
                         f"(allowed: inside the bounds of the surfaces and projectors, x,y,z = {box} m)")


_SAMPLES: dict = {}  # the last surface samples, by (geometry hash, target): a pose edit keeps them


def surface_samples(venue, target_vertices: int = SURFACE_VERTICES) -> SurfaceSamples:
    """Subdivide every surface mesh so that all together hold about ``target_vertices`` vertices.

    Memoized on the venue geometry (surfaces, mirrors, mesh files: ``toolkit.bake.cache.geometry_hash``)
    and the target: an alignment edit of a projector or the viewer reuses them (read-only arrays).
    """
    from toolkit.bake.cache import geometry_hash

    key = (geometry_hash(venue), str(venue.base_dir), int(target_vertices))
    hit = _SAMPLES.get(key)
    if hit is None:
        hit = _surface_samples(venue, target_vertices)
        for a in (hit.points, hit.normals, hit.surface_id, *[x for m in hit.meshes for x in m]):
            a.flags.writeable = False
        _SAMPLES.clear()
        _SAMPLES[key] = hit
    return hit


def _surface_samples(venue, target_vertices: int) -> SurfaceSamples:
    import trimesh

    from toolkit.venue.geometry import surface_mesh

    tms = [surface_mesh(s, venue.base_dir) for s in venue.surfaces]
    area = sum(float(t.area) for t in tms)
    # an equilateral mesh has ~2 triangles per vertex: edge from the area per triangle
    edge = np.sqrt(4.0 * area / (2.0 * target_vertices) / np.sqrt(3.0)) * 1.2
    meshes, names, offsets, pts, nrm, sid = [], [], [], [], [], []
    n = 0
    for i, (s, tm) in enumerate(zip(venue.surfaces, tms)):
        v, f = trimesh.remesh.subdivide_to_size(np.asarray(tm.vertices), np.asarray(tm.faces), max_edge=edge,
                                                max_iter=8)
        sub = trimesh.Trimesh(v, f, process=False)
        vn = np.asarray(sub.vertex_normals, dtype=np.float64)
        meshes.append((np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)))
        names.append(s.name)
        offsets.append(n)
        pts.append(np.asarray(v, dtype=np.float64))
        nrm.append(vn)
        sid.append(np.full(len(v), i, dtype=np.int32))
        n += len(v)
    return SurfaceSamples(meshes, names, offsets, np.concatenate(pts), np.concatenate(nrm), np.concatenate(sid))


def _fov_needed(allv, fwd) -> float:
    ang = np.degrees(np.arccos(np.clip(allv @ fwd, -1.0, 1.0)))
    return float(np.clip(2.0 * np.percentile(ang, 99.5) + 10.0, 60.0, 180.0))


def audience_view(maps, size=VIEW_SIZE, fov_deg: float | None = None, kept=None):
    """A wide-angle (equidistant fisheye) view from the eye towards what the projectors light.

    Its field of view is ``fov_deg``, or (None) just wide enough for the lit directions (99.5% of
    them, plus 10 degrees; 60 to 180). Returns ``(dirs_world (H, W, 3), valid, world_from_view, spec)``.
    ``kept``: the last call's result (``--watch``): it is returned again while the lit directions
    still fit in it and need no view more than 20 degrees narrower, so that successive previews of
    an alignment frame the audience's view alike (and its intent, rendered once, is reused).
    """
    from toolkit.projection import perspective_map
    from toolkit.runtime.demo import _frame_towards

    lit = [pm.dirs[pm.valid] for pm in maps.projectors if pm.valid.any()]
    allv = np.concatenate(lit) if lit else np.array([[0.0, 0.0, 1.0]])
    if kept is not None and fov_deg is None and kept[0].shape[:2] == tuple(size)[::-1]:
        kept_fov = float(kept[3].split("fov=")[1])
        need = _fov_needed(allv, kept[2][:, 2])
        if kept_fov - 20.0 <= need <= kept_fov:
            return kept
    fwd = allv.sum(axis=0)
    fwd = fwd / np.linalg.norm(fwd) if np.linalg.norm(fwd) > 1e-9 else np.array([0.0, 0.0, 1.0])
    if fov_deg is None:
        fov_deg = _fov_needed(allv, fwd)
    spec = f"fisheye:fov={fov_deg:.0f}"
    r = _frame_towards(fwd)
    d_view, valid = perspective_map(spec, tuple(size))
    return d_view @ r.T, valid, r, spec


def _raster_render(ctx, dirs, valid, scene, eye):
    """``Rasterizer.render`` of ``scene`` into the map ``(dirs, valid)`` (a new rasterizer, released after).

    Not kept between the previews of a ``--watch``: after the PNG's VTK frames VTK's EGL context is
    the thread's current one (glcontext's make-current did not change that, measured with
    eglGetCurrentContext), so a rasterizer made before them could not read its buffers after
    ("cannot map the buffer")."""
    from toolkit.raster import Rasterizer

    with Rasterizer(ctx, dirs, valid) as rast:
        return rast.render(scene, eye)


def _rasterize_frames(ctx, maps, scene):
    """Content rasterized into each projector's viewer map: ``(raw, compensated)`` linear frames."""
    from toolkit.runtime.frames import clean_linear, compensated_linear

    raw, comp, coverage = [], [], []
    for pm in maps.projectors:
        if pm.valid.any():
            res = _raster_render(ctx, pm.dirs, pm.valid, scene, maps.eye)
            color = res.color
            coverage.append(np.asarray(res.coverage, dtype=np.float64))
        else:
            color = np.zeros(pm.valid.shape + (3,))
            coverage.append(np.zeros(pm.valid.shape))
        # the linear light only (the signal's gamma is not simulated), through float32 as the frames
        # a projector is sent
        lin = clean_linear(color)
        raw.append(compensated_linear(lin, pm.valid, None, None).astype(np.float32).astype(np.float64))
        comp.append(compensated_linear(lin, pm.valid, pm.brightness, pm.blend_weight).astype(np.float32)
                    .astype(np.float64))
    return raw, comp, coverage


def _gain_pictures(maps):
    """Per projector ``(H, W, 3)`` compensation gain (brightness x blend) as a picture, or None (= 1)."""
    out = []
    for pm in maps.projectors:
        g = pm.valid.astype(np.float64)
        if pm.brightness is not None:
            g = g * pm.brightness
        if pm.blend_weight is not None:
            g = g * pm.blend_weight
        out.append(np.repeat(g[..., None], 3, axis=-1))
    return out


def _errors(sim, direct, mask):
    from toolkit.runtime.simulate import fit_scale

    s = fit_scale(sim, direct, mask)
    fitted = np.clip(sim * s, 0.0, None)
    err = np.abs(fitted - direct)
    e = err[mask]
    mse = float(np.mean(e ** 2)) if e.size else 0.0
    return fitted, err, {
        "pixels": int(mask.sum()),
        "mean_abs": float(e.mean()) if e.size else None,
        "rms": float(np.sqrt(mse)) if e.size else None,
        "p99_abs": float(np.percentile(e, 99)) if e.size else None,
        "psnr_db": float(10 * np.log10(1.0 / mse)) if e.size and mse > 0 else None,
        "scale": s,
    }


def build_preview(venue, *, eye=None, content: str | None = None, effects: str | None = None,
                  scale: float = 0.25, bake_dir=None, view_size=VIEW_SIZE, view_fov_deg: float | None = None,
                  contrast: float | None = None, surface_vertices: int = SURFACE_VERTICES, ctx=None,
                  bake_method: str = "auto", keep: dict | None = None, log=lambda s: None) -> Preview:
    """Compute a :class:`Preview` of ``venue`` (a loaded Venue).

    Parameters
    ----------
    eye : (3,) metres, optional -- default: the venue's viewer
    content : scene spec, optional -- default: the venue's content
    effects : ``--effects`` spec (see :func:`toolkit.preview.effects.resolve_effects`)
    scale : projector resolution used for the simulation (quality figures are for the real one)
    bake_dir : bake cache folder (default: a temporary one)
    ctx : moderngl context, optional (one is made when None)
    bake_method : "auto" (the GPU bake where the scene is analytic), "gl" or "numpy"
        (:func:`toolkit.bake.cache.bake_method`). With a ``bake_dir`` the cache files are written in
        the background, after the passes are in memory.
    keep : dict, optional -- state kept from one preview to the next of a ``--watch``: the audience
        view's framing while the light fits in it, and what depends only on it, the eye, the
        geometry and the content (the intent rendered from the eye, the ray cast from the eye).
    """
    from toolkit.raster import load_scene
    from toolkit.raster.scene import scene_hash
    from toolkit.runtime.session import resolve_scene_spec
    from toolkit.venue.resize import scaled_venue

    timings = {}
    t0 = time.perf_counter()
    active = resolve_effects(venue.effects, effects)
    v = with_effects(venue, active)
    eye = np.asarray(v.viewer.position if eye is None else eye, dtype=np.float64).reshape(-1)
    if eye.shape != (3,) or not np.isfinite(eye).all():
        raise InputError(f"--viewer {eye!r}: expected X,Y,Z in metres")
    check_viewer_inside(v, eye)
    if not (0 < scale <= 1):
        raise InputError(f"--scale {scale!r} (allowed: 0 < scale <= 1)")
    vs = scaled_venue(v, scale) if scale != 1.0 else v
    scene = load_scene(resolve_scene_spec(v, content))

    from toolkit.gl import gl_context

    own_ctx = ctx is None
    cm = gl_context() if own_ctx else None
    if own_ctx:
        ctx = cm.__enter__()
    try:
        return _build(v, vs, active, eye, scene, scene_hash(scene), scale, bake_dir, view_size, view_fov_deg,
                      contrast, surface_vertices, ctx, bake_method, keep, log, timings, t0)
    finally:
        if own_ctx:
            cm.__exit__(None, None, None)


def _build(v, vs, active, eye, scene, scene_key, scale, bake_dir, view_size, view_fov_deg, contrast,
           surface_vertices, ctx, bake_method, keep, log, timings, t0) -> Preview:
    from toolkit.bake.cache import bake_venue
    from toolkit.bake.raycast import trace
    from toolkit.bake.scene import build_trace_scene
    from toolkit.gl import renderer_string
    from toolkit.maps.blend import CoverageLocator
    from toolkit.maps.compute import compute_maps
    from toolkit.projection.maps import run_together

    t = time.perf_counter()
    tmp = None
    if bake_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="vstk-preview-")
        bake_dir = tmp.name
    res = bake_venue(vs, Path(bake_dir), method=bake_method, ctx=ctx, background=tmp is None,
                     progress=lambda n, s, *f: None if f else log(f"preview: bake {n}: {s}"))
    bakes = [e.bake for e in res.projectors]
    rebaked = list(res.rebaked)
    timings["bake_s"] = time.perf_counter() - t
    if tmp is not None:
        tmp.cleanup()

    t = time.perf_counter()
    maps = compute_maps(vs, bakes, eye)
    timings["maps_s"] = time.perf_counter() - t
    warnings = list(maps.warnings) + [w for b in bakes for w in b.warnings]

    renderer = renderer_string(ctx)
    t = time.perf_counter()
    frames_raw, frames_comp, _ = _rasterize_frames(ctx, maps, scene)
    timings["frames_s"] = time.perf_counter() - t
    view = audience_view(maps, tuple(view_size), view_fov_deg, kept=None if keep is None else keep.get("view"))
    view_dirs, view_valid, r_view, view_model = view
    t = time.perf_counter()
    from toolkit.bake.cache import geometry_hash

    # what depends on the audience view, the eye and the content (every array the renderer reads) only
    view_key = (view_model, r_view.tobytes(), view_valid.shape, eye.tobytes(), scene_key, geometry_hash(v))
    kept_view = keep.get("view_work") if keep is not None else None
    if kept_view is not None and kept_view["key"] == view_key:
        direct, direct_cov, tr = kept_view["direct"], kept_view["direct_cov"], kept_view["trace"]
    else:
        direct_res = _raster_render(ctx, view_dirs.astype(np.float32), view_valid, scene, eye)
        direct = np.clip(np.asarray(direct_res.color, dtype=np.float64), 0.0, 1.0)
        direct_cov = np.asarray(direct_res.coverage, dtype=np.float64)
        tr = None
    timings["direct_s"] = time.perf_counter() - t

    t = time.perf_counter()
    by = {p.name: p for p in vs.projectors}
    locators = [CoverageLocator(b.world_position, b.hit, b.surface_id, normals=b.surface_normal) for b in bakes]
    lights = [L.projector_light(by[b.name], b, active) for b in bakes]
    quality = [pixel_quality(b, loc, eye, seen=pm.valid, scale=scale) for b, loc, pm in zip(bakes, locators, maps.projectors)]
    gains = _gain_pictures(maps)
    timings["quality_s"] = time.perf_counter() - t

    # --- light on the surfaces (dense vertex samples) and the audience's view (ray cast from the eye,
    # the light there, against the content from the eye): independent, on two threads (numpy and
    # the k-d tree's queries run without the GIL); each stage's seconds are its own, overlapping
    def light_on_surfaces():
        t = time.perf_counter()
        ss = surface_samples(v, surface_vertices)
        located = L.locate_all(locators, ss.points, ss.surface_id, ss.normals)
        pts = L.lit_points(active, lights, bakes, located)  # taps and full-white gain once, for the four lights
        light_comp, count = L.light_at(active, lights, bakes, located, frames_comp, contrast=contrast, points=pts)
        light_raw, _ = L.light_at(active, lights, bakes, located, frames_raw, contrast=contrast, points=pts)
        white_raw, _ = L.light_at(active, lights, bakes, located, [None] * len(bakes), contrast=contrast, points=pts)
        white_comp, _ = L.light_at(active, lights, bakes, located, gains, contrast=contrast, points=pts)
        surface = {"light_comp": light_comp, "light_raw": light_raw, "white_raw": white_raw[:, 0],
                   "white_comp": white_comp[:, 0], "count": count, "located": located}
        surface.update(_surface_quality(quality, maps, located, len(ss.points)))
        surface["interior"] = _interior_samples(maps, located, count)
        timings["surfaces_s"] = time.perf_counter() - t
        return ss, surface

    def audience_stage():
        nonlocal tr
        t = time.perf_counter()
        h, w = view_valid.shape
        d = view_dirs.reshape(-1, 3)
        ok = view_valid.reshape(-1)
        if tr is None:
            tr = trace(build_trace_scene(v, with_mirrors=False), np.broadcast_to(eye, d.shape),
                       np.where(ok[:, None], d, [0.0, 0.0, 1.0]), max_bounces=0, valid=ok)
            if keep is not None:
                keep["view"] = view
                keep["view_work"] = {"key": view_key, "direct": direct, "direct_cov": direct_cov, "trace": tr}
        hit = tr.surface_index >= 0
        loc_view = L.locate_all(locators, tr.position[hit], tr.surface_index[hit], tr.normal[hit])
        sims = {}
        pts_view = L.lit_points(active, lights, bakes, loc_view)
        for key, pics in (("comp", frames_comp), ("raw", frames_raw)):
            lux, cnt = L.light_at(active, lights, bakes, loc_view, pics, contrast=contrast, points=pts_view)
            img = np.zeros((h * w, 3))
            img[hit] = lux
            sims[key] = img.reshape(h, w, 3)
            if key == "comp":
                lit = np.zeros(h * w, dtype=bool)
                lit[np.flatnonzero(hit)] = cnt > 0
                lit = lit.reshape(h, w)
        mask = lit & (direct_cov > 0.999) & view_valid
        fit_comp, err_comp, e_comp = _errors(sims["comp"], direct, mask)
        fit_raw, err_raw, e_raw = _errors(sims["raw"], direct, mask)
        audience = {"dirs": view_dirs, "valid": view_valid, "world_from_view": r_view, "model": view_model,
                    "direct": direct, "direct_coverage": direct_cov, "lit": lit, "mask": mask,
                    "sim_comp": fit_comp, "sim_raw": fit_raw, "lux_comp": sims["comp"], "lux_raw": sims["raw"],
                    "err_comp": err_comp, "err_raw": err_raw, "errors": {"compensated": e_comp, "uncompensated": e_raw}}
        timings["audience_s"] = time.perf_counter() - t
        return audience

    (ss, surface), audience = run_together(light_on_surfaces, audience_stage)

    t = time.perf_counter()
    table = quality_table(vs, v, bakes, maps, quality, lights, surface, active, scale)
    timings["table_s"] = time.perf_counter() - t
    timings["total_s"] = time.perf_counter() - t0
    return Preview(venue=v, active=active, eye=eye, scale=scale, bakes=bakes, maps=maps, lights=lights,
                   frames_raw=frames_raw, frames_comp=frames_comp, quality=quality, surfaces=ss,
                   surface=surface, audience=audience, table=table, warnings=warnings, timings_s=timings,
                   gl_renderer=renderer, rebaked=rebaked)


def interior_pixels(valid: np.ndarray) -> np.ndarray:
    """Pixels of ``valid`` whose 8 neighbours are valid too (one pixel in from every edge)."""
    from scipy.ndimage import binary_erosion

    return binary_erosion(valid, structure=np.ones((3, 3), dtype=bool), border_value=0)


def _interior_samples(maps, located, count) -> np.ndarray:
    """Surface samples lit, seen by the viewer, and one pixel inside the seen coverage of every
    projector that lights them (where uniformity is measured: at an edge a sample mixes in the
    black of the next pixel)."""
    ok = count > 0
    for pm, loc in zip(maps.projectors, located):
        inner = interior_pixels(pm.valid)
        r = np.clip(np.floor(loc.v).astype(np.int64), 0, inner.shape[0] - 1)
        c = np.clip(np.floor(loc.u).astype(np.int64), 0, inner.shape[1] - 1)
        ok &= ~loc.found | inner[r, c]
    return ok


def _surface_quality(quality, maps, located, n) -> dict:
    """Quality maps on the surface samples: from the projector lighting each point most densely."""
    from toolkit.preview.light import remap_lit

    out = {k: np.zeros(n) for k in ("px_per_deg", "px_per_m", "stretch", "incidence_deg", "blend_max")}
    best = np.full(n, -1.0)
    for q, pm, loc in zip(quality, maps.projectors, located):
        idx = np.flatnonzero(loc.found)
        if idx.size == 0:
            continue
        u, v = loc.u[idx], loc.v[idx]
        # nearest pixel (quality maps hold 0 outside their validity: no bilinear mixing with it)
        r = np.clip(v.astype(np.int64), 0, q["valid"].shape[0] - 1)
        c = np.clip(u.astype(np.int64), 0, q["valid"].shape[1] - 1)
        pm_m = q["px_per_m"][r, c]
        take = pm_m > best[idx]
        sel = idx[take]
        best[sel] = pm_m[take]
        for k in ("px_per_deg", "px_per_m", "stretch", "incidence_deg"):
            out[k][sel] = q[k][r, c][take]
        if pm.blend_weight is not None:
            out["blend_max"][idx] = np.maximum(out["blend_max"][idx], remap_lit(pm.blend_weight, pm.blend_weight > 0, u, v))
        else:
            out["blend_max"][idx] = 1.0
    return out


def quality_table(vs, v, bakes, maps, quality, lights, surface, active, scale) -> dict:
    """Figures per projector and for the venue (see docs/preview.md for their definitions)."""
    rows = []
    full = {p.name: tuple(p.resolution) for p in v.projectors}
    for b, q, pm, lt in zip(bakes, quality, maps.projectors, lights):
        from toolkit.preview.light import gain

        lit_y, lit_x = np.nonzero(b.hit)
        g = np.zeros(b.hit.shape)
        g[b.hit] = gain(active, lt, b, lit_x + 0.5, lit_y + 0.5, pixels=b.hit)  # at the lit pixels' centres
        comp = g.copy()
        if pm.brightness is not None:
            comp = comp * pm.brightness
        inner = interior_pixels(pm.valid)
        others = bakes and len(bakes) > 1
        ov = None
        if pm.blend_weight is not None:
            ov = b.hit & (pm.blend_weight < 1.0 - 1e-9)
        seen = q["seen"]
        ppd = summarize(q["px_per_deg"], seen)
        rows.append({
            "projector": b.name, "resolution": list(full[b.name]), "simulated_at": list(b.resolution),
            "lit_pct": 100.0 * float(b.hit.mean()),
            "px_per_deg": ppd, "pct_at_acuity": (100.0 * float((q["px_per_deg"][seen] >= ACUITY_PX_PER_DEG).mean())
                                                 if seen.any() else None),
            "px_per_m": summarize(q["px_per_m"], q["valid"]),
            "stretch": summarize(q["stretch"], q["valid"]),
            "incidence_deg": summarize(q["incidence_deg"], b.hit),
            "overlap_pct": (100.0 * float(ov.sum()) / max(1, int(b.hit.sum()))) if ov is not None else (0.0 if not others else None),
            "blend_weight": summarize(pm.blend_weight, b.hit) if pm.blend_weight is not None else None,
            "illuminance_lux" if lt.lumens_given else "illuminance_rel": (
                summarize(g, b.hit) if lt.lumens_given else summarize(g / max(g.max(), 1e-30), b.hit)),
            "uniformity_before": uniformity(g, inner),
            "uniformity_after": uniformity(comp, inner),
        })
    lit = surface["count"] > 0
    lumens_given = all(lt.lumens_given for lt in lights)
    wr, wc = surface["white_raw"], surface["white_comp"]
    venue_row = {
        "projector": "venue", "surface_samples": int(lit.size), "lit_pct": 100.0 * float(lit.mean()),
        "px_per_deg": summarize(surface["px_per_deg"], lit & (surface["px_per_deg"] > 0)),
        "px_per_m": summarize(surface["px_per_m"], lit & (surface["px_per_m"] > 0)),
        "stretch": summarize(surface["stretch"], lit & (surface["stretch"] > 0)),
        "incidence_deg": summarize(surface["incidence_deg"], lit),
        "overlap_count": {str(k): int((surface["count"] == k).sum()) for k in range(int(surface["count"].max()) + 1)},
        "illuminance_lux" if lumens_given else "illuminance_rel": (
            summarize(wr, lit) if lumens_given else summarize(wr / max(wr.max(), 1e-30), lit)),
        "uniformity_before": uniformity(wr, surface["interior"]),
        "uniformity_after": uniformity(wc, surface["interior"]),
        "uniformity_p1_p99_before": robust_uniformity(wr, surface["interior"]),
        "uniformity_p1_p99_after": robust_uniformity(wc, surface["interior"]),
    }
    return {"projectors": rows, "venue": venue_row, "acuity_px_per_deg": ACUITY_PX_PER_DEG,
            "effects": sorted(active)}


def preview_outputs(prev) -> dict:
    """The preview's outputs by name (:data:`toolkit.preview.effects.OUTPUTS`), each a list of arrays
    (a missing array is an empty one, so that "computed or not" compares too)."""
    none = np.zeros(0)
    arr = lambda x: none if x is None else np.asarray(x)  # noqa: E731
    s, a = prev.surface, prev.audience
    return {
        "bake": [x for b in prev.bakes for x in (b.world_position, b.surface_normal, b.hit, b.path_length,
                                                 arr(b.cos_incidence), arr(b.mirror_point), b.status)],
        "brightness": [arr(pm.brightness) for pm in prev.maps.projectors],
        "blend": [arr(pm.blend_weight) for pm in prev.maps.projectors],
        "frames_compensated": list(prev.frames_comp),
        "frames_raw": list(prev.frames_raw),
        "light_compensated": [s["light_comp"], s["white_comp"], a["lux_comp"]],
        "light_raw": [s["light_raw"], s["white_raw"], a["lux_raw"]],
        "geometry_quality": [q[k] for q in prev.quality for k in ("px_per_m", "stretch", "px_per_deg", "incidence_deg")]
                            + [s["count"]],
    }
