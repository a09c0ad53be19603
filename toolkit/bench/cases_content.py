"""Content classes: the sphere rasterizer against cube faces and one rectilinear view, per kind of content.

Issue 14: a live show renders whatever content it is given. Five classes
(:mod:`toolkit.bench.content_scenes`: closed meshes, a triangle soup, the demo content, a few large
triangles, lines and particles) on the 1280x720 fisheye 180° map and the baked mirror-dome map; for
each, every method in the same round robin (:func:`toolkit.bench.runner.time_round_robin`): the
sphere rasterizer's steps and tile sizes, cube faces 512 and 1024 with and without MSAA 4 (resampled
through the map), and one ordinary 90° rectilinear view of the same content through GL's own rasterizer
at the map's size (the floor: no sphere, no resampling; no accuracy, it is another view).

Accuracy: the edge coverage error of :func:`toolkit.bench.cases_raster.accuracy` on a fixed random
sample of 32x32 blocks. Ground truth: Embree ray casting at 16x16 samples per pixel for the triangle
classes; for the classes with lines and particles the sphere rasterizer's own hard tests (bstep) on a
4x4 sub-pixel map, box-filtered (16 point samples per pixel of the exact primitives: the ray caster has
no pixel-wide lines).

The profile table gives, per class and sphere setting, the median stage times of the timed frames
(setup, binning, list walk = the raster passes, shading, readback) and the fine tile lists.
"""

from __future__ import annotations

import statistics

import numpy as np

from toolkit.bench.baselines import CubeFaceBaseline, Frame, RectilinearView
from toolkit.bench.cases_raster import (BLOCK_PX, TIMING_SIZE, accuracy, accuracy_blocks, fisheye_workload, frame_of,
                                        mirror_dome_workload, raycast_blocks, take_blocks)
from toolkit.bench.content_scenes import CLASS_IDS, CLASS_TITLES, make_content, widened_lines
from toolkit.bench.runner import time_round_robin

GT_GRID = 16          # ray-cast ground truth: samples per pixel along each axis
GT_SPHERE_SS = 4      # sphere ground truth: sub-pixels per pixel along each axis
GT_BAND_BLOCKS = 6    # block rows per band of the sphere ground truth (a 4x4 sub-pixel band: about 0.6 GB)
ACCURACY_FRACTION = 1 / 20
QUICK_ACCURACY_FRACTION = 1 / 40
QUICK_SIZES = {"triangles": 20_000, "lines": 2_000, "particles": 10_000}  # --quick: a fifth of the content
#: the demo with its own materials (textures, bump maps, Phong): one extra row at the default setting; the
#: class's comparison draws the demo unlit on every method, as the cube and rectilinear baselines can only
MATERIALS_SETTING = ("gpstep", 8, "compute")
MATERIALS_LABEL = "sphere gpstep t8, the demo's own materials (textures, bump, Phong; more work than the baselines)"
ROUNDS = 4  # a frame took 0.5-4 s on the shared VM of the first run (8 engineers on 2 cores): more did not fit
QUICK_ROUNDS = 3


def sphere_settings(quick: bool) -> list[tuple[str, int, str]]:
    """``(step, tile, backend)`` of the sphere rasterizer (depth mode): the compute backend with every step
    at tile 8, pstep and gpstep at 16 (the CLI's old default and gpstep's); the fragment backend
    (:mod:`toolkit.raster.frag_raster`, no tiles) with every step (quick: gpstep and bstep)."""
    if quick:
        return [("pstep", 16, "compute"), ("gpstep", 8, "compute"), ("bstep", 8, "compute"),
                ("gpstep", 8, "fragment"), ("bstep", 8, "fragment")]
    # tile 4 is left out: it loses fragments on some pixels (tests/raster/test_defaults.py, xfail)
    return ([(s, 8, "compute") for s in ("bstep", "pstep", "gpstep")] + [("pstep", 16, "compute"), ("gpstep", 16, "compute")]
            + [(s, 8, "fragment") for s in ("bstep", "pstep", "gpstep")])


def min_corner_settings(quick: bool) -> list[tuple[str, int, str, str]]:
    """The default settings once more with a triangle's edge ramps combined by their minimum, as (1b)
    prints it (``corners="min"``; the others use the corner model): what the accuracy costs in time."""
    return [("gpstep", 8, "compute", "min")] + ([] if quick else [("pstep", 8, "compute", "min")])


def sphere_label(step: str, tile: int, backend: str, corners: str = "overlap") -> str:
    label = f"sphere {step} t{tile}" if backend == "compute" else f"sphere {step} fragment"
    return label if corners == "overlap" else f"{label}, corners min (1b)"


def cube_settings(quick: bool) -> list[tuple[int, int]]:
    if quick:
        return [(512, 0), (1024, 0)]
    return [(f, ms) for f in (512, 1024) for ms in (0, 4)]


class ContentMethods:
    """Every method bound to one workload and content class; the sphere runs keep their stage times."""

    def __init__(self, ctx, wl, content, rasterizers: dict, size=TIMING_SIZE):
        self.ctx, self.wl, self.c, self.size = ctx, wl, content, tuple(size)
        self.rasterizers = rasterizers  # (tile, backend) -> Rasterizer of this map (shared by the classes)
        self.cubes = {}
        self.rect = None
        self.stages: dict = {}  # label -> list of per-frame stage dicts

    def sphere(self, label, step, tile, backend="compute", corners="overlap", materials: bool = False) -> Frame:
        key = (tile, backend)
        if key not in self.rasterizers:
            from toolkit.raster import Rasterizer

            self.rasterizers[key] = Rasterizer(self.ctx, self.wl.dirs, self.wl.valid, tile=tile, backend=backend)
        r = self.rasterizers[key]
        scene = self.c.scene_materials if materials else self.c.scene
        res = r.render(scene, self.wl.eye, step=step, hsr="depth", cull_back=self.c.cull_back, corners=corners)
        t = res.timings_ms
        self.stages.setdefault(label, []).append({
            "setup": t["setup_only"], "binning": t["coarse_binning"] + t["gpu_binning"],
            "list walk": t["gpu"] - t["gpu_binning"] - t["shading"], "shading": t["shading"],
            "readback": t["readback"], "upload": t["upload"],
            "pairs": r.last_lists["pairs"], "mean list": r.last_lists["mean"], "max list": r.last_lists["max"],
            "big prims": r.last_lists.get("big prims", 0)})
        return frame_of(res)

    def _faces(self):
        """The faces the baselines draw: those the sphere rasterizer draws with this class's culling."""
        from toolkit.bench.baselines import faces_drawn

        if self.c.cull_back is False:
            return self.c.tris.faces
        return faces_drawn(self.c.tris.vertices, self.c.tris.faces, self.wl.eye)

    def cube(self, face, msaa) -> Frame:
        key = (face, msaa)
        if key not in self.cubes:
            cb = CubeFaceBaseline(self.ctx, face, msaa, self.wl.dirs.astype(np.float32), self.wl.valid)
            cb.set_scene(self.c.tris.vertices, self._faces(), self.c.tris.colors, self.wl.eye, self.c.sprites)
            self.cubes[key] = cb
        cb = self.cubes[key]
        cb.render()
        return cb.read()

    def rectilinear(self) -> Frame:
        if self.rect is None:
            self.rect = RectilinearView(self.ctx, self.size, 90.0)
            self.rect.set_scene(self.c.tris.vertices, self._faces(), self.c.tris.colors, self.wl.eye, self.c.sprites)
        return self.rect.render()

    def release(self):
        for cb in self.cubes.values():
            cb.content.release()
        if self.rect is not None:
            self.rect.release()


def sphere_ground_truth(ctx, wl, content, ys, xs, n: int = GT_SPHERE_SS) -> Frame:
    """The sphere rasterizer's bstep (hard tests) on an ``n x n`` sub-pixel map, box-filtered, for the
    blocks ``(ys, xs) (K, B, B)``: rendered one band of :data:`GT_BAND_BLOCKS` block rows at a time (each band with 2 pixel rows
    of margin, so that the derivatives at the blocks are those of the whole map), lines ``n`` times as
    wide in sub-pixels."""
    from toolkit.raster import Rasterizer
    from toolkit.raster.result import box_resolve

    H, W = wl.valid.shape
    K, B, _ = ys.shape
    scene = widened_lines(content.scene, n)
    out = {k: np.zeros((K, B, B) + s) for k, s in (("color", (3,)), ("coverage", ()), ("depth", ()))}
    band_rows = ys[:, 0, 0] // (B * GT_BAND_BLOCKS)
    pad = 2
    for band in np.unique(band_rows):
        y0 = max(0, band * B * GT_BAND_BLOCKS - pad)
        y1 = min(H, (band + 1) * B * GT_BAND_BLOCKS + pad)
        py, px = np.mgrid[y0:y1, 0:W]
        d, ok = wl.sample_dirs_at(n, py.ravel(), px.ravel())
        h = y1 - y0
        sub_d = d.reshape(h, W, n, n, 3).transpose(0, 2, 1, 3, 4).reshape(h * n, W * n, 3)
        sub_ok = ok.reshape(h, W, n, n).transpose(0, 2, 1, 3).reshape(h * n, W * n)
        with Rasterizer(ctx, sub_d, sub_ok, tile=8) as r:
            res = r.render(scene, wl.eye, step="bstep", hsr="depth", cull_back=content.cull_back)
        fr = box_resolve(res, sub_ok, n)
        for k in np.flatnonzero(band_rows == band):
            yy, xx = ys[k] - y0, xs[k]
            out["color"][k] = fr.color[yy, xx]
            out["coverage"][k] = fr.coverage[yy, xx]
            out["depth"][k] = fr.depth[yy, xx]
    return Frame(**out)


def _methods(quick: bool):
    out = [("sphere", sphere_label(s, t, b), (s, t, b)) for s, t, b in sphere_settings(quick)]
    out += [("sphere", sphere_label(*a), a) for a in min_corner_settings(quick)]
    out += [("cube", f"cube {f}{' MSAA4' if m else ''}", (f, m)) for f, m in cube_settings(quick)]
    out += [("rect", "rectilinear 90° view (floor)", ())]
    return out


def _median_stages(runs: list[dict]) -> dict:
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def content_classes(ctx, cfg, *, size=None, sizes: dict | None = None, classes=CLASS_IDS) -> list[dict]:
    """The content-class table (time and edge error of every method per class and map) and the profile.
    ``size``, ``sizes`` and ``classes``: a smaller map, content and class list (tests); default the
    issue's 1280x720 and counts."""
    size = TIMING_SIZE if size is None else tuple(size)
    if sizes is None and cfg.quick:
        sizes = QUICK_SIZES
    fraction = QUICK_ACCURACY_FRACTION if cfg.quick else ACCURACY_FRACTION
    rounds = QUICK_ROUNDS if cfg.quick else ROUNDS
    rows, prof_rows, notes = [], [], []
    makers = (fisheye_workload,) if cfg.quick else (fisheye_workload, mirror_dome_workload)
    listed = _methods(cfg.quick)
    for make in makers:
        wl = make(size)
        mapname = "fisheye 180°" if "fisheye" in wl.name else "mirror dome"
        ys, xs = accuracy_blocks(wl.valid, fraction)
        valid_b = wl.valid[ys, xs]
        rasterizers: dict = {}
        for cid in classes:
            content = make_content(cid, wl.eye, wl.dirs, wl.valid, sizes=sizes)
            if content.gt == "raycast":
                gt = raycast_blocks(content.tris, wl, GT_GRID, ys, xs)
            else:
                gt = sphere_ground_truth(ctx, wl, content, ys, xs)
            m = ContentMethods(ctx, wl, content, rasterizers, size)
            last: dict = {}
            fns = {}
            listed_c = list(listed)
            if content.scene_materials is not None:  # the demo with its own materials: more work than the baselines do
                listed_c.append(("sphere+materials", MATERIALS_LABEL, MATERIALS_SETTING))
            for family, label, args in listed_c:
                def run(family=family, label=label, args=args):
                    if family == "sphere":
                        last[label] = m.sphere(label, *args)
                    elif family == "sphere+materials":
                        last[label] = m.sphere(label, *args, materials=True)
                    elif family == "cube":
                        last[label] = m.cube(*args)
                    else:
                        last[label] = m.rectilinear()
                fns[label] = run
            timings = time_round_robin(fns, repeat=rounds, warmup=cfg.warmup)
            class_rows = []
            for family, label, args in listed_c:
                t = timings[label]
                row = {"map": mapname, "class": cid, "method": label, "family": family, "median_ms": t.median_ms,
                       "min–max": f"{t.min_ms:.0f}–{t.max_ms:.0f}", "runs": len(t.runs_ms)}
                if family != "rect":
                    acc = accuracy(take_blocks(last[label], ys, xs), gt, valid_b)
                    row.update({"edge px": acc["edge px"], "edge cov err mean": acc["edge cov err mean"],
                                "empty/interior exact %": acc["empty/interior exact %"]})
                class_rows.append(row)
                if family.startswith("sphere"):
                    st = _median_stages(m.stages[label][-len(t.runs_ms):])
                    prof_rows.append({"map": mapname, "class": cid, "method": label, "median_ms": t.median_ms,
                                      **{k: st[k] for k in ("setup", "binning", "list walk", "shading", "readback")},
                                      "pairs": int(st["pairs"]), "mean list": st["mean list"],
                                      "max list": int(st["max list"]), "big prims": int(st["big prims"])})
            notes += _class_notes(mapname, cid, content.description, class_rows)
            rows += class_rows
            m.release()
        for r in rasterizers.values():
            r.release()
    w, h = size
    intro = (f"ms/frame (with readback to numpy) at {w}x{h}, every method of a class in the same round robin "
             f"({rounds} rounds after {cfg.warmup} warm-up run each; a slow phase of the shared machine hits them "
             "alike). Sphere rasterizer: depth mode, its default culling (cull_back 'auto': the back faces of "
             "closed parts the eye is outside of, here the closed class's; the other classes have none and are "
             "drawn two-sided), and the cube faces and the rectilinear view draw the same faces; a triangle's edge ramps combined by the corner model (their pairwise "
             "overlaps, toolkit/raster/fragments.py) except in the rows marked 'corners min (1b)'. Cube faces: six 90° GL views resampled bilinearly through the map; lines are "
             "camera-facing ribbons of their width at the map's local pixel angle, particles exact sphere sprites "
             "(geometry shader + ray-sphere fragment test); unlit. The demo is drawn unlit and untextured by every "
             "method (base colour x vertex colours: the baselines' picture), and once more by the sphere rasterizer "
             "with its own materials (textures, bump maps, Phong lighting), a row that does more work than the "
             "baselines. Rectilinear: one 90° GL view of the same content "
             f"at {w}x{h} with colour and distance read back (the floor; no accuracy, it is another view). "
             f"Accuracy on {ys.shape[0]} random {BLOCK_PX}x{BLOCK_PX} blocks per map against Embree ray casting at "
             f"{GT_GRID}x{GT_GRID} samples per pixel (classes closed, soup, large) or the sphere rasterizer's hard "
             f"tests (bstep) at {GT_SPHERE_SS}x{GT_SPHERE_SS} sub-pixels, box-filtered (demo, lines+particles: "
             "pixel-wide lines have no ray-cast definition).")
    sections = [{
        "id": "content_classes", "title": "Content classes — sphere rasterizer vs cube faces vs one rectilinear view",
        "intro": intro,
        "columns": ["map", "class", "method", "median_ms", "min–max", "runs", "edge px", "edge cov err mean",
                    "empty/interior exact %"],
        "rows": rows, "notes": notes,
    }, {
        "id": "content_profile", "title": "Content classes — where the sphere rasterizer's time goes",
        "intro": "Medians over the timed frames of the table above, ms: setup (CPU primitives and GPU triangle "
                 "setup with its read-backs), binning (coarse lists in numpy + the GPU refinement passes), list "
                 "walk (the raster passes over the fine tile lists, finished), shading (Phong pass), readback. "
                 "pairs: listed (fine tile, primitive) pairs; mean / max list: entries per non-empty fine tile "
                 "(every pixel of a tile evaluates its whole list). Fragment backend: binning = the footprint pass "
                 "(culling, inverse lookups) and the CPU binning of its large primitives on 16-px tiles, list walk = "
                 "the footprints through GL's rasterizer and the resolve pass, pairs = drawn footprints (one per "
                 "small primitive, one per (tile, primitive) of the large ones), big prims = primitives drawn on "
                 "their tiles (large, curved, or across the map's border or a seam).",
        "columns": ["map", "class", "method", "median_ms", "setup", "binning", "list walk", "shading", "readback",
                    "pairs", "mean list", "max list", "big prims"],
        "rows": prof_rows, "notes": [],
    }]
    return sections


def _class_notes(mapname, cid, desc, rows) -> list[str]:
    """Per class: for every cube setting the fastest sphere setting both faster and at least as accurate,
    and the best sphere time against the rectilinear floor."""
    sphere = [r for r in rows if r["family"] == "sphere"]
    out = []
    head = f"{mapname}, {CLASS_TITLES[cid]} ({desc})"
    parts = []
    for b in (r for r in rows if r["family"] == "cube"):
        better = [s for s in sphere if s["median_ms"] < b["median_ms"] and s["edge cov err mean"] <= b["edge cov err mean"]]
        if better:
            s = min(better, key=lambda r: r["median_ms"])
            parts.append(f"{b['method']} ({b['median_ms']:.0f} ms, {b['edge cov err mean']:.3f}) beaten by "
                         f"{s['method'].replace('sphere ', '')} ({s['median_ms']:.0f} ms, {s['edge cov err mean']:.3f})")
        else:
            parts.append(f"{b['method']} ({b['median_ms']:.0f} ms, {b['edge cov err mean']:.3f}): NOT beaten")
    rect = next(r for r in rows if r["family"] == "rect")
    fastest = min(sphere, key=lambda r: r["median_ms"])
    parts.append(f"fastest sphere {fastest['method'].replace('sphere ', '')} {fastest['median_ms']:.0f} ms = "
                 f"{fastest['median_ms'] / rect['median_ms']:.1f}x the rectilinear view ({rect['median_ms']:.0f} ms)")
    mat = next((r for r in rows if r["family"] == "sphere+materials"), None)
    if mat is not None:
        parts.append(f"with the demo's own materials (textures, bump, Phong) {mat['median_ms']:.0f} ms")
    out.append(head + ": " + "; ".join(parts))
    return out
