"""Benchmark cases of ``vstk preview --watch`` (the alignment loop of the mirror dome, 1920x1080 through
the sphere mirror): the bake per path (numpy float64 against the GPU compute pass; the mesh path with
one Embree cast per bounce against a cast per mesh), and from a saved pose edit to the updated preview."""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

from toolkit.bench.runner import time_round_robin


def _load() -> str:
    return f"{os.getloadavg()[0]:.1f}" if hasattr(os, "getloadavg") else "?"


def bake_paths(ctx, cfg) -> dict:
    """Bake rows: the same 1920x1080 projector (scale 0.5 in quick mode), every path in one round robin."""
    from toolkit.bake import raycast
    from toolkit.bake.gl_trace import GLTracer
    from toolkit.bake.passes import bake_projector
    from toolkit.bake.scene import build_trace_scene
    from toolkit.venue import default_venue_path, load_venue
    from toolkit.venue.resize import scaled_venue

    venue = load_venue(default_venue_path())
    v = scaled_venue(venue, 0.5) if cfg.quick else venue
    proj = v.projectors[0]
    dome = v.surfaces[0]
    v_mesh = v.model_copy(update={"surfaces": [dome.model_copy(update={"segments": 448})]})  # ~100k triangles
    exact = build_trace_scene(v)
    mesh = build_trace_scene(v_mesh, geometry="mesh")
    n_tris = sum(len(s.faces) for s in mesh.surfaces + mesh.mirrors)
    tracer = GLTracer(ctx, exact)
    joint_group = raycast.TraceScene.mesh_group
    import numpy as np

    def per_mesh():  # the mesh path as it was: each mesh cast on its own, mirror normals re-cast
        raycast.TraceScene.mesh_group = lambda self, shapes: None
        try:
            return bake_projector(v_mesh, proj, scene=mesh)
        finally:
            raycast.TraceScene.mesh_group = joint_group

    from toolkit.bake.rays import lens_rays, rays_to_world

    o, d, valid = rays_to_world(proj.world_from_projector(), lens_rays(proj.lens, tuple(proj.resolution), set()))
    group = mesh.mesh_group(list(mesh.surfaces) + list(mesh.mirrors))
    rays32 = np.concatenate([o[valid], d[valid]], axis=1).astype(np.float32)

    def primary():  # Embree alone: one cast of every primary ray into the meshes (the 0.35 s figure)
        import open3d as o3d

        group.scene.cast_rays(o3d.core.Tensor(rays32))

    last: dict = {}
    fns = {
        "numpy": lambda: last.update(numpy=bake_projector(v, proj, scene=exact)),
        "gl": lambda: last.update(gl=bake_projector(v, proj, scene=exact, tracer=tracer)),
        "mesh_per_mesh": lambda: last.update(mesh_old=per_mesh()),
        "mesh_joint": lambda: last.update(mesh=bake_projector(v_mesh, proj, scene=mesh)),
        "embree_primary": primary,
    }
    load0 = _load()
    group.cast_s = 0.0
    t = time_round_robin(fns, repeat=cfg.repeat, warmup=1)
    joint_cast_ms = 1e3 * group.cast_s / (cfg.repeat + 1)  # per joint bake (the primary() casts are not counted)
    stages = dict(tracer.timings_s)
    tracer.release()
    a, b = last["gl"], last["numpy"]
    both = a.hit & b.hit

    pos_err = float(np.abs(a.world_position - b.world_position)[both].max()) if both.any() else float("nan")
    status_diff = int((a.status != b.status).sum())
    mesh_diff = int((last["mesh"].status != last["mesh_old"].status).sum())
    res = f"{proj.resolution[0]}x{proj.resolution[1]}"
    rows = [
        {"path": "analytic dome, numpy float64 (the reference; `vstk bake`)", "projector": res,
         "median ms": t["numpy"].median_ms, "min–max": f"{t['numpy'].min_ms:.0f}–{t['numpy'].max_ms:.0f}",
         "runs": len(t["numpy"].runs_ms), "notes": "lens rays + trace + passes"},
        {"path": "analytic dome, GPU compute pass (float32, trace.comp)", "projector": res,
         "median ms": t["gl"].median_ms, "min–max": f"{t['gl'].min_ms:.0f}–{t['gl'].max_ms:.0f}",
         "runs": len(t["gl"].runs_ms),
         "notes": (f"last run: dispatch {1e3 * stages['dispatch_s']:.0f}, read-back {1e3 * stages['readback_s']:.0f}, "
                   f"to float64 {1e3 * stages['to_float64_s']:.0f} ms; vs numpy: max |dS| {1e3 * pos_err:.4f} mm, "
                   f"{status_diff} of {a.status.size} pixels another status")},
        {"path": f"dome mesh + mirror mesh ({n_tris} triangles), a cast per mesh (as before)", "projector": res,
         "median ms": t["mesh_per_mesh"].median_ms,
         "min–max": f"{t['mesh_per_mesh'].min_ms:.0f}–{t['mesh_per_mesh'].max_ms:.0f}",
         "runs": len(t["mesh_per_mesh"].runs_ms), "notes": "Open3D/Embree, float64 refinement"},
        {"path": f"dome mesh + mirror mesh ({n_tris} triangles), one Embree cast per bounce", "projector": res,
         "median ms": t["mesh_joint"].median_ms,
         "min–max": f"{t['mesh_joint'].min_ms:.0f}–{t['mesh_joint'].max_ms:.0f}",
         "runs": len(t["mesh_joint"].runs_ms),
         "notes": (f"of which Embree's cast_rays {joint_cast_ms:.0f} ms a bake (mean, summed over its threads); {mesh_diff} pixels another "
                   "status than a cast per mesh")},
        {"path": f"Embree alone: one cast_rays of the {int(valid.sum())} primary rays into the meshes", "projector": res,
         "median ms": t["embree_primary"].median_ms,
         "min–max": f"{t['embree_primary'].min_ms:.0f}–{t['embree_primary'].max_ms:.0f}",
         "runs": len(t["embree_primary"].runs_ms), "notes": "the floor of the mesh path (float32 rays in, no refinement)"},
    ]
    return {"id": "preview_bake", "title": "Bake paths of the alignment loop: 1920x1080 through the sphere mirror",
            "intro": ("The mirror dome's projector baked by every path, in one round robin (each round runs every "
                      f"path once, so the shared machine's slow phases hit them alike). GL renderer: "
                      f"{_renderer(ctx)}. Load average at the start: {load0} on {os.cpu_count()} cores."),
            "columns": ["path", "projector", "median ms", "min–max", "runs", "notes"], "rows": rows}


def _renderer(ctx) -> str:
    from toolkit.gl import renderer_string

    return renderer_string(ctx)


def watch_updates(cfg) -> dict:
    """Watch rows: ``watch_venue`` on a copy of the mirror dome, a pose edit saved after each update."""
    import yaml

    from toolkit.preview.watch import watch_venue
    from toolkit.venue import default_venue_path

    rows = []
    n = 3 if cfg.quick else max(4, cfg.repeat)
    scales = (0.25,) if cfg.quick else (1.0, 0.25)
    load0 = _load()
    for scale in scales:
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            d = yaml.safe_load(Path(default_venue_path()).read_text())
            path = tmp / "venue.yaml"
            path.write_text(yaml.safe_dump(d))
            k = [0]

            def edit(_update):
                k[0] += 1  # a technician nudges the projector: its key changes, it alone re-bakes
                d["projectors"][0]["pose"]["position"] = [0.0, -0.9 + 0.001 * k[0], 0.4]
                time.sleep(0.05)
                path.write_text(yaml.safe_dump(d) + "#" * k[0])

            ups = watch_venue(path, output=tmp / "p.png", bake_dir=tmp / "bake", scale=scale, max_updates=n + 1,
                              on_update=edit, log=lambda s: None)  # the default poll, as users get
        steady = ups[1:]  # the first update bakes from nothing and builds the 3D scene and the figure
        secs = [1e3 * u["seconds"] for u in steady]
        med = statistics.median(secs)
        mid = min(steady, key=lambda u: abs(1e3 * u["seconds"] - med))
        w, h = d["projectors"][0]["resolution"]
        rows.append({
            "update": "save a pose edit -> PNG + JSON written (vstk preview --watch)",
            "simulated at": f"{round(w * scale)}x{round(h * scale)} (scale {scale:g})",
            "median ms": med, "min–max": f"{min(secs):.0f}–{max(secs):.0f}", "runs": len(secs),
            "first update ms": f"{1e3 * ups[0]['seconds']:.0f}",
            "of which (median run, ms)": ", ".join(f"{key[:-2]} {1e3 * val:.0f}" for key, val in mid["stages_s"].items()
                                                   if key != "total_s"),
        })
    notes = []
    for r in rows:
        met = r["median ms"] <= 1000.0
        if r["simulated at"].startswith("1920x1080"):
            notes.append(f"Target (1 s from save to updated preview at 1920x1080): {'met' if met else 'NOT met'} - "
                         f"median {r['median ms']:.0f} ms on this shared 2-core VM with llvmpipe. Where it goes: "
                         f"{r['of which (median run, ms)']}.")
        else:
            notes.append(f"At {r['simulated at']} (the preview's default scale): {'within' if met else 'over'} 1 s - "
                         f"median {r['median ms']:.0f} ms, of which {r['of which (median run, ms)']}.")
    return {"id": "preview", "title": "vstk preview --watch: from a saved pose edit to the updated preview (mirror dome)",
            "notes": notes,
            "intro": ("A real `watch_venue` on a copy of the mirror dome: after each update the projector's position is "
                      "saved 1 mm further, so it alone re-bakes (on the GPU: analytic dome and sphere mirror), then the "
                      "maps, the content into the projector, the light on the surface samples and the audience's view "
                      "(its framing, its intent from the eye and its ray cast kept while the light fits in it; these two "
                      "stages run at once on two threads, so their times overlap), "
                      "the quality table and the PNG (12 panels: the 3D scene updated in place, 11 VTK shots "
                      "without MSAA, composed with Pillow) and JSON. "
                      "The cache files are written on a thread, after the update. An update's time starts when the "
                      "watch's poll (every 20 ms) first sees the saved file and includes the wait for it to hold still "
                      "('settle'). The issue's target is 1 s from save "
                      f"to updated preview at 1920x1080. Load average at the start: {load0} on {os.cpu_count()} cores."),
            "columns": ["update", "simulated at", "median ms", "min–max", "runs", "first update ms",
                        "of which (median run, ms)"],
            "rows": rows}


def preview_watch(ctx, cfg) -> list[dict]:
    """Both sections: the bake paths and the watch loop."""
    return [bake_paths(ctx, cfg), watch_updates(cfg)]
