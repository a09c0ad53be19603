"""Rasterization: the visual-sphere rasterizer's settings against the classic baselines, same run.

Workloads: a 180-degree fisheye map and a baked mirror-dome viewer map (no analytic inverse), a
~100k-triangle scene filling every direction. Timing and accuracy come from the same frames at
1280x720: the accuracy is measured on a fixed random sample of 32x32-pixel blocks of the timed map
(the same blocks for every method) against Open3D ray casting at 16x16 samples per pixel there.

Why blocks of the timed map and not a smaller map: a method's accuracy depends on its sampling
density relative to the map (a 512-pixel cube face is 1.4 samples per map pixel at 1280x720 but 5.7 at
320x180) and on the size of the triangles in pixels (about 4 px at 1280x720, 1 px at 320x180), so a
reduced map measures a different workload than the one timed.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from toolkit.bench.baselines import (CubeFaceBaseline, Frame, interpolate_map, interpolate_map_at, raycast_render,
                                     subpixel_offsets)
from toolkit.bench.runner import time_it, time_round_robin
from toolkit.bench.scenes import ArrayScene, bench_scene

TIMING_SIZE = (1280, 720)
BLOCK_PX = 32
ACCURACY_FRACTION = 1 / 10       # of the map's blocks (full run)
QUICK_ACCURACY_FRACTION = 1 / 40
GT_GRID = 16
BENCH_TRIANGLES = 100_000
TRIANGLE_COUNTS = (1_000, 10_000, 100_000, 1_000_000)
RESOLUTIONS = ((640, 360), (1280, 720), (1920, 1080), (3840, 2160))


@dataclasses.dataclass
class Workload:
    name: str
    dirs: np.ndarray
    valid: np.ndarray
    eye: np.ndarray
    sample_dirs: callable  # (n) -> (dirs (H, W, n*n, 3), valid (H, W, n*n))
    sample_dirs_at: callable  # (n, ys, xs) -> (dirs (K, n*n, 3), valid (K, n*n)) for pixels (ys, xs) (K,)

    def subpixel_map(self, n: int):
        """The ``n x n`` sub-pixel grid of every pixel as one ``(n H, n W)`` map (for supersampling)."""
        d, ok = self.sample_dirs(n)
        h, w = self.valid.shape
        return (d.reshape(h, w, n, n, 3).transpose(0, 2, 1, 3, 4).reshape(h * n, w * n, 3),
                ok.reshape(h, w, n, n).transpose(0, 2, 1, 3).reshape(h * n, w * n))


def _subpixel_st(ys, xs, off, size):
    w, h = size
    return np.stack([(xs[..., None] + 0.5 + off[:, 0]) / w, (ys[..., None] + 0.5 + off[:, 1]) / h], axis=-1)


def fisheye_workload(size) -> Workload:
    from toolkit.projection import parse_model, perspective_map

    model = parse_model("fisheye:fov=180")
    dirs, valid = perspective_map(model, size)
    w, h = size

    def sample(n):
        ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
        d, ok = model.unproject(_subpixel_st(ys, xs, subpixel_offsets(n), size), size)
        return d, ok & valid[..., None]

    def sample_at(n, ys, xs):
        d, ok = model.unproject(_subpixel_st(ys.astype(np.float64), xs.astype(np.float64), subpixel_offsets(n), size), size)
        return d, ok & valid[ys, xs][:, None]

    return Workload("fisheye 180°", dirs, valid, np.zeros(3), sample, sample_at)


def mirror_dome_workload(size) -> Workload:
    from toolkit.bake.passes import bake_projector
    from toolkit.bake.scene import build_trace_scene
    from toolkit.maps.viewer import viewer_map
    from toolkit.venue import default_venue_path, load_venue
    from toolkit.venue.resize import scaled_venue

    venue = load_venue(default_venue_path())
    p = venue.projectors[0]
    v = scaled_venue(venue, size[0] / p.resolution[0])
    bake = bake_projector(v, v.projectors[0], scene=build_trace_scene(v))
    eye = np.asarray(v.viewer.position, dtype=np.float64)
    dirs, valid = viewer_map(bake.world_position, bake.hit, eye, normals=bake.surface_normal)
    return Workload("mirror dome (baked)", dirs, valid, eye,
                    lambda n: interpolate_map(dirs, valid, subpixel_offsets(n)),
                    lambda n, ys, xs: interpolate_map_at(dirs, valid, ys, xs, subpixel_offsets(n)))


def accuracy_blocks(valid: np.ndarray, fraction: float, block: int = BLOCK_PX, seed: int = 11):
    """A fixed random sample of ``block x block`` blocks of the map that hold valid pixels.

    Returns ``(ys, xs)``, each ``(K, block, block) int``: the pixel rows and columns of the blocks.
    """
    h, w = valid.shape
    by, bx = np.mgrid[0:h // block, 0:w // block]
    by, bx = by.ravel(), bx.ravel()
    has = np.array([valid[y * block:(y + 1) * block, x * block:(x + 1) * block].any() for y, x in zip(by, bx)])
    cand = np.flatnonzero(has)
    k = max(1, min(len(cand), int(round(fraction * len(by)))))
    pick = np.sort(np.random.default_rng(seed).choice(cand, size=k, replace=False))
    oy, ox = np.mgrid[0:block, 0:block]
    return by[pick, None, None] * block + oy, bx[pick, None, None] * block + ox


def take_blocks(fr: Frame, ys, xs) -> Frame:
    """The pixels of the blocks ``(ys, xs)`` of a full frame: arrays ``(K, B, B, ...)``."""
    return Frame(color=fr.color[ys, xs], coverage=fr.coverage[ys, xs], depth=fr.depth[ys, xs])


def raster_scene(sc: ArrayScene):
    from toolkit.raster import Material, Mesh, Scene

    return Scene(meshes=[Mesh(sc.vertices, sc.faces, colors=sc.colors)], materials=[Material(shading="unlit")])


def frame_of(res) -> Frame:
    """The frame as the GL rasterizer returns it (float32 views, as the cube baseline's frame): no
    per-frame float64 copies in the timed region (fresh 30 MB arrays cost 20-1500 ms of page faults
    on the benchmark VM); :func:`accuracy` works in float64 on the sampled blocks."""
    return Frame(color=res.color, coverage=res.coverage, depth=res.depth)


def accuracy(fr: Frame, gt: Frame, valid: np.ndarray) -> dict:
    """Edge coverage error (mean, max), colour PSNR, depth error and seam pixels against ``gt``.

    Arrays are one map ``(H, W)`` or a stack of blocks ``(K, B, B)`` (neighbourhoods stay inside a block).
    """
    from scipy.ndimage import minimum_filter

    edge = valid & (gt.coverage > 0) & (gt.coverage < 1)
    cov_err = np.abs(fr.coverage - gt.coverage)
    full = valid & (gt.coverage == 1.0)
    size = (1, 3, 3) if valid.ndim == 3 else 3
    inner = full & (minimum_filter(np.where(full, 1.0, 0.0), size=size, mode="constant") == 1.0)
    mse = float(np.mean((fr.color[valid] - gt.color[valid]) ** 2)) if valid.any() else 0.0
    dmask = full & (fr.coverage > 0.5)
    return {
        "edge px": int(edge.sum()),
        "edge cov err mean": float(cov_err[edge].mean()) if edge.any() else 0.0,
        "edge cov err max": float(cov_err[edge].max()) if edge.any() else 0.0,
        "empty/interior exact %": 100.0 * float(np.mean(cov_err[valid & ~edge] < 1e-6)) if (valid & ~edge).any() else 100.0,
        "PSNR dB": 10 * np.log10(1.0 / max(mse, 1e-12)),
        "depth err mean (m)": float(np.abs(fr.depth - gt.depth)[dmask].mean()) if dmask.any() else None,
        "seam px": int(np.sum(inner & (np.abs(fr.coverage - 1.0) > 1e-2))),
    }


def _sphere_settings(quick: bool):
    """``(step, hsr, tile, supersample)``: every step x HSR mode at tile 8 (the fastest tile here; 4 and 16
    were slower), and 2x2 and 3x3 supersampling (the accuracy end)."""
    steps = ("bstep", "pstep", "gpstep")
    if quick:
        return [("bstep", "depth", 8, 1), ("pstep", "depth", 8, 1), ("gpstep", "depth", 8, 1),
                ("pstep", "depth", 8, 2)]
    return ([(s, h, 8, 1) for s in steps for h in ("depth", "front-to-back")]
            + [("pstep", "depth", 8, 2), ("gpstep", "depth", 8, 2), ("pstep", "depth", 8, 3)])


def _cube_settings(quick: bool):
    if quick:
        return [(512, 0), (1024, 0)]
    return [(f, ms) for f in (512, 1024, 2048) for ms in (0, 4)]


SPP_GRIDS = (1, 2, 4)  # 1, 4, 16 samples per pixel
FAST_MS = 300  # methods whose fastest probe frame took less are timed in their own, longer round robin
PROBE_RUNS = 2
QUICK_SPP_GRIDS = (1,)


class Methods:
    """Every method bound to one workload and scene: ``run(key) -> Frame``."""

    def __init__(self, ctx, wl: Workload, sc: ArrayScene, quick: bool):
        self.ctx, self.wl, self.sc = ctx, wl, sc
        self.scene = raster_scene(sc)
        self.rasterizers = {}  # (tile, supersample) -> Rasterizer, made on first use (map upload, cones)
        self.cubes = {}
        self.samples = {}

    def sphere(self, step, hsr, tile, ss=1) -> Frame:
        # every benchmark object is a closed mesh: back faces are culled (cull_back "auto", the default,
        # culls them all here), and the cube baseline draws the same front faces (faces_drawn)
        if (tile, ss) not in self.rasterizers:
            from toolkit.raster import Rasterizer

            sub = self.wl.subpixel_map(ss) if ss > 1 else None
            self.rasterizers[tile, ss] = Rasterizer(self.ctx, self.wl.dirs, self.wl.valid, tile=tile, supersample=ss,
                                                    subpixel_map=sub)
        return frame_of(self.rasterizers[tile, ss].render(self.scene, self.wl.eye, step=step, hsr=hsr))

    def cube(self, face, msaa) -> Frame:
        key = (face, msaa)
        if key not in self.cubes:
            cb = CubeFaceBaseline(self.ctx, face, msaa, self.wl.dirs.astype(np.float32), self.wl.valid)
            from toolkit.bench.baselines import faces_drawn

            cb.set_scene(self.sc.vertices, faces_drawn(self.sc.vertices, self.sc.faces, self.wl.eye), self.sc.colors,
                         self.wl.eye)
            self.cubes[key] = cb
        cb = self.cubes[key]
        cb.render()
        return cb.read()

    def raycast(self, grid) -> Frame:
        if grid not in self.samples:
            self.samples[grid] = self.wl.sample_dirs(grid)
        d, ok = self.samples[grid]
        return raycast_render(self.sc.vertices, self.sc.faces, self.sc.colors, d, ok, self.wl.eye)

    def release(self):
        for r in self.rasterizers.values():
            r.release()


def _all_methods(quick):
    out = [("sphere", f"sphere {s} {h} t{t}" + (f" ss{n}" if n > 1 else ""), (s, h, t, n))
           for s, h, t, n in _sphere_settings(quick)]
    out += [("cube", f"cube {f}{' MSAA4' if m else ''}", (f, m)) for f, m in _cube_settings(quick)]
    out += [("raycast", f"ray cast {g * g} spp", (g,)) for g in (QUICK_SPP_GRIDS if quick else SPP_GRIDS)]
    return out


def _call(methods: Methods, family, args) -> Frame:
    return getattr(methods, family)(*args)


def raycast_blocks(sc: ArrayScene, wl: Workload, grid: int, ys, xs) -> Frame:
    """Ray cast ``grid x grid`` samples per pixel for the pixels of the blocks ``(ys, xs) (K, B, B)`` only."""
    K, B, _ = ys.shape
    d, ok = wl.sample_dirs_at(grid, ys.ravel(), xs.ravel())
    fr = raycast_render(sc.vertices, sc.faces, sc.colors, d.reshape(K * B, B, -1, 3), ok.reshape(K * B, B, -1), wl.eye)
    return Frame(color=fr.color.reshape(K, B, B, 3), coverage=fr.coverage.reshape(K, B, B),
                 depth=fr.depth.reshape(K, B, B))


def raster_methods(ctx, cfg) -> list[dict]:
    """ms/frame at 1280x720 for every method x setting, both workloads, and the accuracy of the same
    frames on a fixed sample of blocks against a 16x16 ray cast."""
    from toolkit.bench.plots import plot_error_vs_time

    n_tris = BENCH_TRIANGLES
    fraction = QUICK_ACCURACY_FRACTION if cfg.quick else ACCURACY_FRACTION
    sections = []
    # the quick run keeps to the fisheye workload (the mirror-dome map needs a bake first)
    for make in (fisheye_workload,) if cfg.quick else (fisheye_workload, mirror_dome_workload):
        wl = make(TIMING_SIZE)
        sc = bench_scene(n_tris, eye=wl.eye)
        ys, xs = accuracy_blocks(wl.valid, fraction)
        valid_b = wl.valid[ys, xs]
        # ground truth: 16 x 16 samples per pixel, ray cast, on the sampled blocks
        gt = raycast_blocks(sc, wl, GT_GRID, ys, xs)
        methods = Methods(ctx, wl, sc, cfg.quick)
        rows = []
        # every method but the 16 spp ray cast (seconds a frame) is timed round-robin, one run of each
        # per round (time_round_robin): a slow phase of the shared VM hits all of them alike. The heavy
        # one is timed alone (rounds of it would take the full run past its 15 minutes)
        listed = _all_methods(cfg.quick)
        last: dict = {}
        fns, warm = {}, {}
        for family, label, args in listed:
            def run(family=family, args=args, label=label):
                last[label] = _call(methods, family, args)

            fns[label] = run
            # the ray caster has nothing to compile or warm: its first (1 spp) run warms the process
            warm[label] = 0 if family == "raycast" and args[0] > 1 else cfg.warmup
        heavy = {label for family, label, args in listed if family == "raycast" and args[0] >= 4}
        rounds = cfg.repeat if cfg.quick else max(cfg.repeat, cfg.raster_rounds)
        # after the warm-up runs, untimed probe runs sort the methods by their cost (a warm-up run may
        # compile; the fastest of PROBE_RUNS, since one probe of cube 512 once took three times its
        # median): the methods of tens of ms get fast_rounds rounds of their own, a round a second or
        # so, so that the VM's phases (seconds long, +-40% here) hit them in pairs and their medians
        # settle; the rest rounds of their own
        warm_ms = {}
        for k, f in fns.items():
            if k in heavy:
                continue
            for i in range(warm[k]):
                f()
            for i in range(PROBE_RUNS):
                t0 = time.perf_counter()
                f()
                warm_ms[k] = min(warm_ms.get(k, np.inf), 1e3 * (time.perf_counter() - t0))
        fast = [k for k in fns if k not in heavy and warm_ms.get(k, np.inf) < FAST_MS]
        slow = [k for k in fns if k not in heavy and k not in fast]
        timings = {}
        if fast:
            timings.update(time_round_robin({k: fns[k] for k in fast}, warmup=0,
                                            repeat=rounds if cfg.quick else max(rounds, cfg.raster_fast_rounds)))
        if slow:
            timings.update(time_round_robin({k: fns[k] for k in slow}, repeat=rounds, warmup=0))
        for label in heavy:
            timings[label] = time_it(fns[label], repeat=cfg.repeat, warmup=warm[label], budget_s=60)
        for family, label, args in listed:
            t = timings[label]
            if family == "raycast":  # per pixel independent: the sampled pixels alone give the same values
                fr_b = raycast_blocks(sc, wl, args[0], ys, xs)
            else:
                fr_b = take_blocks(last[label], ys, xs)
            acc = accuracy(fr_b, gt, valid_b)
            rows.append({"method": label, "family": family, "median_ms": t.median_ms,
                         "min–max": f"{t.min_ms:.0f}–{t.max_ms:.0f}", "runs": len(t.runs_ms), **acc})
        methods.release()
        slug = "fisheye" if "fisheye" in wl.name else "mirror_dome"
        plot = cfg.plots_dir / f"raster_{slug}_edge_error_vs_ms.png"
        pts = [{"label": r["method"].replace("sphere ", "").replace("ray cast ", "rc "), "family": r["family"],
                "median_ms": r["median_ms"], "err": r["edge cov err mean"]} for r in rows]
        plot_error_vs_time(plot, f"{wl.name}: edge coverage error vs time ({n_tris // 1000}k triangles)", pts,
                           "err", "mean edge-pixel coverage error (vs 16x16 ray cast)")
        notes = _dominance_notes(rows)
        w, h = TIMING_SIZE
        sections.append({
            "id": f"raster_{slug}",
            "title": f"Rasterization methods — {wl.name} map, {sc.n_triangles} triangles",
            "intro": f"ms/frame (with readback to numpy) at {w}x{h}, timed round-robin: after the warm-up runs "
                     f"each round runs every method of its group once, so that the shared machine's slow "
                     f"phases hit the methods of a group alike: the methods whose faster of {PROBE_RUNS} probe runs "
                     f"(after the warm-up) took under {FAST_MS} ms ({len(fast)}) in {max(rounds, cfg.raster_fast_rounds) if not cfg.quick else rounds} "
                     f"rounds, the others in {rounds} (the 16 spp ray cast, seconds a frame, is timed on its own, "
                     f"{cfg.repeat} runs). Accuracy of the same {w}x{h} frames on "
                     f"{ys.shape[0]} random {BLOCK_PX}x{BLOCK_PX} blocks ({int(valid_b.sum())} valid pixels, the "
                     f"same blocks for every method) against ray casting at {GT_GRID}x{GT_GRID} samples per "
                     "pixel (for the baked map the sub-pixel directions are bilinear in the map); measuring at "
                     "the timed resolution keeps each method's sampling density and the triangles' size in "
                     "pixels those of the timed workload. 'seam px': pixels whose 3x3 neighbourhood is fully "
                     "covered in the ground truth but whose coverage is not 1 ± 0.01. Ray casting has no "
                     "warm-up run of its own at 4 and 16 spp (nothing to compile; the 1 spp runs come first; "
                     "4 spp has its probe runs).",
            "columns": ["method", "median_ms", "min–max", "runs", "edge px", "edge cov err mean", "edge cov err max",
                        "empty/interior exact %", "PSNR dB", "depth err mean (m)", "seam px"],
            "rows": rows,
            "plots": [str(plot.relative_to(cfg.repo / "docs")) if plot.is_relative_to(cfg.repo / "docs") else str(plot)],
            "notes": notes,
        })
    return sections


def _dominance_notes(rows: list[dict]) -> list[str]:
    """For every baseline setting: the fastest sphere setting that is both faster and at least as accurate."""
    notes = []
    sphere = [r for r in rows if r["family"] == "sphere"]
    for b in (r for r in rows if r["family"] != "sphere"):
        better = [s for s in sphere if s["median_ms"] < b["median_ms"] and s["edge cov err mean"] <= b["edge cov err mean"]]
        if better:
            s = min(better, key=lambda r: r["median_ms"])
            notes.append(f"{b['method']} ({b['median_ms']:.0f} ms, edge err {b['edge cov err mean']:.3f}): beaten by "
                         f"{s['method']} ({s['median_ms']:.0f} ms, {s['edge cov err mean']:.3f})")
        else:
            notes.append(f"{b['method']} ({b['median_ms']:.0f} ms, edge err {b['edge cov err mean']:.3f}): "
                         "NO sphere setting is both faster and at least as accurate in this run")
    return notes


def scaling(ctx, cfg) -> dict:
    """Time vs triangles (1k -> 1M) and vs resolution (640x360 -> 3840x2160), fisheye map."""
    from toolkit.bench.plots import plot_scaling

    tri_counts = (TRIANGLE_COUNTS[0], TRIANGLE_COUNTS[2]) if cfg.quick else TRIANGLE_COUNTS
    sizes = RESOLUTIONS[:2] if cfg.quick else RESOLUTIONS
    methods = (("sphere", "sphere pstep depth t8", ("pstep", "depth", 8, 1)),
               ("cube", "cube 1024", (1024, 0)),
               ("raycast", "ray cast 1 spp", (1,)))
    rows = []
    series_t = {label: ([], []) for _, label, _ in methods}
    wl = fisheye_workload(TIMING_SIZE)
    for n in tri_counts:
        sc = bench_scene(n, eye=wl.eye)
        m = Methods(ctx, wl, sc, True)
        for family, label, args in methods:
            t = time_it(lambda: _call(m, family, args), repeat=cfg.repeat, warmup=1, budget_s=60)
            rows.append({"axis": "triangles", "value": sc.n_triangles, "size": f"{TIMING_SIZE[0]}x{TIMING_SIZE[1]}",
                         "method": label, "median_ms": t.median_ms, "min–max": f"{t.min_ms:.0f}–{t.max_ms:.0f}"})
            series_t[label][0].append(sc.n_triangles)
            series_t[label][1].append(t.median_ms)
        m.release()
    series_r = {label: ([], []) for _, label, _ in methods}
    sc = bench_scene(BENCH_TRIANGLES)
    for size in sizes:
        same = tuple(size) == tuple(TIMING_SIZE) and sc.n_triangles in series_t[methods[0][1]][0]
        wl_s = None if same else fisheye_workload(size)
        m = None if same else Methods(ctx, wl_s, sc, True)
        for family, label, args in methods:
            if same:  # the triangle series' row at this size and count: the same measurement
                row = next(r for r in rows if r["axis"] == "triangles" and r["value"] == sc.n_triangles
                           and r["method"] == label)
                rows.append(dict(row, axis="resolution", value=size[0] * size[1]))
                median = row["median_ms"]
            else:
                t = time_it(lambda: _call(m, family, args), repeat=cfg.repeat, warmup=1, budget_s=60)
                rows.append({"axis": "resolution", "value": size[0] * size[1], "size": f"{size[0]}x{size[1]}",
                             "method": label, "median_ms": t.median_ms, "min–max": f"{t.min_ms:.0f}–{t.max_ms:.0f}"})
                median = t.median_ms
            series_r[label][0].append(size[0] * size[1])
            series_r[label][1].append(median)
        if m is not None:
            m.release()
    p1 = cfg.plots_dir / "scaling_triangles.png"
    p2 = cfg.plots_dir / "scaling_resolution.png"
    plot_scaling(p1, f"time vs triangles (fisheye {TIMING_SIZE[0]}x{TIMING_SIZE[1]})", series_t, "triangles")
    plot_scaling(p2, "time vs resolution (100k triangles)", series_r, "pixels")
    notes = []
    for label, (xs, ys) in series_t.items():
        if len(xs) >= 3:
            i1 = int(np.argmin(np.abs(np.log(np.asarray(xs) / 1e3))))
            i100 = int(np.argmin(np.abs(np.log(np.asarray(xs) / 1e5))))
            notes.append(f"{label}: time(100k) / time(1k) = {ys[i100] / ys[i1]:.1f}" + (" (target <= 15)" if label.startswith("sphere") else ""))
    rel = [str(p.relative_to(cfg.repo / "docs")) if p.is_relative_to(cfg.repo / "docs") else str(p) for p in (p1, p2)]
    return {"id": "scaling", "title": "Scaling: time vs triangles and vs resolution",
            "intro": "Fisheye 180° map; the scene is the benchmark's icosphere field; times include readback. The "
                     f"{TIMING_SIZE[0]}x{TIMING_SIZE[1]} row of the resolution series is the triangle series' "
                     "measurement at the same count (not measured twice).",
            "columns": ["axis", "value", "size", "method", "median_ms", "min–max"], "rows": rows,
            "plots": rel, "notes": notes}
