"""Benchmark cases of the live path (demo venue) and the bake.

Live path, per viewer move and frame: viewer map update (numpy reference vs the GL pass), brightness
and blend, rasterization into the projector map, compensation, output. Bake: per projector, onto the
analytic surfaces and onto a ~100k-triangle mesh of the same dome, through the mirror.
"""

from __future__ import annotations

import numpy as np

from toolkit.bench.runner import time_it


def _max_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Largest angle between paired directions, radians (atan2 form: exact near 0, unlike acos)."""
    if a.size == 0:
        return 0.0
    a = a.astype(np.float64)
    cross = np.linalg.norm(np.cross(a, b), axis=-1)
    return float(np.max(np.arctan2(cross, np.sum(a * b, axis=-1))))


def live_path(ctx, cfg) -> list[dict]:
    """Stage timings of the live path and of the bake, for the default venue (and the blend on room-mapping)."""
    from toolkit.bake.passes import bake_projector
    from toolkit.bake.scene import build_trace_scene
    from toolkit.io import write_exr, write_image
    from toolkit.maps.blend import blend_weights
    from toolkit.maps.gl_pass import ViewerMapPass
    from toolkit.maps.viewer import brightness_mask, viewer_map
    from toolkit.raster import Rasterizer, load_scene
    from toolkit.runtime.frames import compensate
    from toolkit.venue import default_venue_path, load_venue
    from toolkit.venue.resize import scaled_venue
    import tempfile
    from pathlib import Path

    venue = load_venue(default_venue_path())
    rows_bake, rows_live = [], []
    scales = (0.5,) if cfg.quick else (0.5, 1.0)
    for scale in scales:
        v = scaled_venue(venue, scale)
        proj = v.projectors[0]
        res = f"{proj.resolution[0]}x{proj.resolution[1]}"
        for geometry in ("exact", "mesh"):
            if geometry == "mesh":
                dome = v.surfaces[0]
                # about 100k triangles: segments^2 * 2 * (rings / segments) for a hemisphere
                v_mesh = v.model_copy(update={"surfaces": [dome.model_copy(update={"segments": 448})]})
                scene = build_trace_scene(v_mesh, geometry="mesh")
                n_tris = int(sum(len(getattr(s, "faces", ())) for s in scene.surfaces))
                vv = v_mesh
            else:
                scene = build_trace_scene(v, geometry="exact")
                n_tris = 0
                vv = v
            t = time_it(lambda: bake_projector(vv, proj, scene=scene), repeat=cfg.repeat,
                        warmup=1, budget_s=60)
            rows_bake.append({
                "projector": f"{proj.name} {res}", "surface": "analytic dome" if geometry == "exact"
                else f"dome mesh, {n_tris} triangles", "through mirror": proj.mirror is not None,
                "median ms": t.median_ms, "min–max": f"{t.min_ms:.0f}–{t.max_ms:.0f}", "runs": len(t.runs_ms),
            })

    # live path at the projector's own resolution (1920x1080), one projector
    v = venue
    proj = v.projectors[0]
    bake = bake_projector(v, proj, scene=build_trace_scene(v))
    eye = np.asarray(v.viewer.position, dtype=np.float64)
    eyes = [eye + np.array([0.01 * i, 0.0, 0.0]) for i in range(64)]
    it = iter(range(10 ** 9))
    t_np = time_it(lambda: viewer_map(bake.world_position, bake.hit, eyes[next(it) % 64], normals=bake.surface_normal),
                   repeat=cfg.repeat, warmup=1)
    rows_live.append({"stage": "viewer map update (numpy float64)", "size": "1920x1080",
                      "median ms": t_np.median_ms, "min–max": f"{t_np.min_ms:.1f}–{t_np.max_ms:.1f}"})
    for mode in ("fragment", "compute"):
        vp = ViewerMapPass.from_bake(ctx, bake, v, mode=mode)
        t_gl = time_it(lambda: vp.update(eyes[next(it) % 64]), repeat=max(cfg.repeat, 20), warmup=3, sync=ctx.finish)
        vp.update(eye)
        d_gl, ok_gl = vp.read()[:2]
        vp.release()
        d_np, ok_np = viewer_map(bake.world_position, bake.hit, eye, normals=bake.surface_normal)
        both = ok_gl & ok_np
        ang = _max_angle(d_gl[both], d_np[both])
        rows_live.append({"stage": f"viewer map + brightness update (GL {mode} pass)", "size": "1920x1080",
                          "median ms": t_gl.median_ms, "min–max": f"{t_gl.min_ms:.1f}–{t_gl.max_ms:.1f}",
                          "vs numpy: max angle (rad) / mask diff px": f"{ang:.1e} / {int((ok_gl != ok_np).sum())}"})
    t_b = time_it(lambda: brightness_mask(bake.path_length, bake.hit, cos_incidence=bake.cos_incidence,
                                          inverse_square=True, vignetting=0.1), repeat=cfg.repeat, warmup=1)
    rows_live.append({"stage": "brightness mask (numpy, once per bake)", "size": "1920x1080",
                      "median ms": t_b.median_ms, "min–max": f"{t_b.min_ms:.1f}–{t_b.max_ms:.1f}"})

    # blend weights: room-mapping, three overlapping projectors (once per bake)
    from toolkit.bake.cache import bake_venue

    room = scaled_venue(load_venue(default_venue_path().parent / "room-mapping.yaml"), 0.25 if cfg.quick else 0.5)
    with tempfile.TemporaryDirectory() as tmp:
        rb = bake_venue(room, Path(tmp) / "bake")
        blist = [e.bake for e in rb.projectors]
        t_bl = time_it(lambda: blend_weights(blist), repeat=cfg.repeat, warmup=0, budget_s=60)
    r0 = room.projectors[0].resolution
    rows_live.append({"stage": f"blend weights, {len(blist)} projectors (numpy, once per bake)",
                      "size": f"{r0[0]}x{r0[1]} each", "median ms": t_bl.median_ms,
                      "min–max": f"{t_bl.min_ms:.0f}–{t_bl.max_ms:.0f}"})

    # rasterization of the demo content into the projector's viewer map, compensation, output
    scene = load_scene("builtin:demo")
    for scale in ((0.5,) if cfg.quick else (0.5, 1.0)):
        if scale != 1.0:
            sv = scaled_venue(v, scale)
            sb = bake_projector(sv, sv.projectors[0], scene=build_trace_scene(sv))
        else:
            sb = bake
        dirs, ok = viewer_map(sb.world_position, sb.hit, eye, normals=sb.surface_normal)
        bm, _ = brightness_mask(sb.path_length, sb.hit, cos_incidence=sb.cos_incidence)
        size = f"{sb.hit.shape[1]}x{sb.hit.shape[0]}"
        with Rasterizer(ctx, dirs, ok) as rast:
            t_r = time_it(lambda: rast.render(scene, eye), repeat=cfg.repeat, warmup=1, budget_s=90)
            frame = rast.render(scene, eye)
        rows_live.append({"stage": f"rasterize demo content ({scene.triangle_count} triangles + lines, particles), "
                                   "pstep, depth, with readback", "size": size,
                          "median ms": t_r.median_ms, "min–max": f"{t_r.min_ms:.0f}–{t_r.max_ms:.0f}"})
        t_c = time_it(lambda: compensate(frame.color, ok, bm, None, 2.2), repeat=cfg.repeat, warmup=1)
        rows_live.append({"stage": "compensation (brightness x blend, gamma; numpy)", "size": size,
                          "median ms": t_c.median_ms, "min–max": f"{t_c.min_ms:.1f}–{t_c.max_ms:.1f}"})
        lin, sig = compensate(frame.color, ok, bm, None, 2.2)
        with tempfile.TemporaryDirectory() as tmp:
            t_o = time_it(lambda: write_image(Path(tmp) / "f.png", sig), repeat=cfg.repeat, warmup=1)
            t_e = time_it(lambda: write_exr(Path(tmp) / "f.exr", {"R": lin[..., 0], "G": lin[..., 1], "B": lin[..., 2]}),
                          repeat=cfg.repeat, warmup=1)
        rows_live.append({"stage": "output: 8-bit PNG (atomic write)", "size": size, "median ms": t_o.median_ms,
                          "min–max": f"{t_o.min_ms:.0f}–{t_o.max_ms:.0f}"})
        rows_live.append({"stage": "output: float EXR (atomic write)", "size": size, "median ms": t_e.median_ms,
                          "min–max": f"{t_e.min_ms:.0f}–{t_e.max_ms:.0f}"})
    return [
        {"id": "bake", "title": "Bake per projector (mirror-dome venue, through the spherical mirror)",
         "intro": "One ray per projector pixel through the lens, the exact sphere-mirror bounce (eq. 32), then the "
                  "dome: analytically, or as a triangle mesh ray cast by Open3D (Embree). Scene build excluded.",
         "columns": ["projector", "surface", "through mirror", "median ms", "min–max", "runs"], "rows": rows_bake},
        {"id": "live", "title": "Live path stage timings (mirror-dome venue, one projector)",
         "intro": "Per viewer move: the viewer map (and brightness) update; per frame: rasterization, compensation "
                  "and output. The GL pass times include ctx.finish(). Target for the viewer map + brightness "
                  "update: under 5 ms at 1920x1080.",
         "columns": ["stage", "size", "median ms", "min–max", "vs numpy: max angle (rad) / mask diff px"], "rows": rows_live},
    ]
