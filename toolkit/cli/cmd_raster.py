"""``vstk raster``: render a scene straight into one perspective map (visual-sphere rasterizer)."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Optional

import typer

from toolkit.errors import InputError


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(p) for p in str(text).lower().split("x"))
    except ValueError:
        raise InputError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 1280x720") from None
    if w < 1 or h < 1 or w * h > 1 << 26:
        raise InputError(f"--size {text!r}: width and height must be >= 1 and W*H <= 2^26")
    return w, h


def _vec3(text: str, what: str):
    from toolkit.cli.options import parse_xyz

    return parse_xyz(text, what)


def register(app: typer.Typer) -> None:
    @app.command("raster")
    def raster_cmd(
        map_: str = typer.Option(..., "--map", help="perspective model spec (e.g. 'fisheye:fov=180') or map EXR"),
        scene: str = typer.Option("builtin:demo", "--scene", help="scene JSON, mesh file or builtin:demo"),
        eye: str = typer.Option("0,0,0", "--eye", help="eye position X,Y,Z (world metres)"),
        output: Path = typer.Option(..., "--output", "-o", help="OUT.png (colour) or OUT.exr (R,G,B colour, A coverage, Z distance)"),
        size: Optional[str] = typer.Option(None, "--size", help="WIDTHxHEIGHT (needed with a model spec)"),
        step: Optional[str] = typer.Option(None, "--step", help="bstep | pstep | gpstep (default: the benchmark's fastest, gpstep)"),
        hsr: str = typer.Option("depth", "--hsr", help="depth | front-to-back | sum"),
        corners: Optional[str] = typer.Option(None, "--corners", help="how a triangle's edge ramps combine: overlap "
                                              "(default: their pairwise overlaps, exact at a right-angled corner) | "
                                              "min (their minimum, as eq. 1b prints it; corners over-covered)"),
        cull: str = typer.Option("auto", "--cull", help="back faces: auto (default: those of closed meshes the eye "
                                 "cannot see, the picture's visible surface unchanged) | back (every mesh's) | none (two-sided)"),
        tile: Optional[int] = typer.Option(None, "--tile", help="tile size in pixels (4, 8, 16; default: the benchmark's fastest, 8)"),
        backend: Optional[str] = typer.Option(None, "--backend", help="compute (tile lists in compute shaders) | fragment "
                                              "(footprints through GL's rasterizer; depth mode, no --supersample); "
                                              "default: the benchmark's fastest (toolkit/raster/steps.py)"),
        repeat: int = typer.Option(1, "--repeat", help="render N frames (timings after one warm-up frame)"),
        timings: Optional[Path] = typer.Option(None, "--timings", help="write steady-state frame times to this JSON"),
        reference: bool = typer.Option(False, "--reference", help="use the float64 numpy reference (small maps)"),
        supersample: int = typer.Option(1, "--supersample", help="N x N sub-pixel samples per pixel, box-filtered (1-4)"),
        frames: Optional[str] = typer.Option(None, "--frames", help="render a sequence: frames A:B[:STEP] "
                                             "(B exclusive) into the folder -o DIR as DIR/frame_NNNNNN.png"),
        fps: float = typer.Option(30.0, "--fps", help="sequence: frames per second (frame f shows time f/fps)"),
        viewer_path: Optional[Path] = typer.Option(None, "--viewer-path", help="sequence: CSV of t_s,x,y,z eye positions"),
        workers: Optional[int] = typer.Option(None, "--workers", help="sequence: N workers on a local Ray instance"),
        cluster: Optional[str] = typer.Option(None, "--cluster", help="sequence: HOST:PORT of a running Ray cluster"),
        chunk: int = typer.Option(8, "--chunk", help="sequence: frames per task"),
        fmt: str = typer.Option("png", "--format", help="sequence: png, exr or png+exr"),
        video: bool = typer.Option(False, "--video", help="sequence: also DIR/sequence.mp4"),
        force: bool = typer.Option(False, "--force", help="sequence: render again over another job's frames in DIR"),
        as_json: bool = typer.Option(False, "--json", help="sequence: print a JSON summary"),
    ) -> None:
        """Render a scene into a perspective map (a domemaster or a 360 frame from a 3D scene).

        The map's directions are taken as directions in the scene's frame, from the eye at --eye.
        """
        import numpy as np

        from toolkit.raster import steps as _defaults

        step = _defaults.DEFAULT_STEP if step is None else step
        tile = _defaults.DEFAULT_TILE if tile is None else tile
        from toolkit.raster.frag_raster import BACKENDS

        if backend is not None and backend not in BACKENDS:
            raise InputError(f"--backend {backend!r}: allowed {', '.join(BACKENDS)}")
        if frames is not None:
            from toolkit.cli.farm_progress import raster_sequence_cli

            if backend is not None:
                raise InputError("--backend applies to one frame; a sequence uses the default backend")
            if corners is not None:
                raise InputError("--corners applies to one frame; a sequence uses the default corner model")
            if cull != "auto":
                raise InputError("--cull applies to one frame; a sequence uses the default (auto)")

            if reference or repeat != 1 or timings is not None:
                raise InputError("--reference, --repeat and --timings apply to one frame, not to --frames")
            raster_sequence_cli(map_, output, frames=frames, fps=fps, scene=scene, eye=_vec3(eye, "--eye"),
                                viewer_path=viewer_path, size=_size(size) if size else None, step=step, hsr=hsr,
                                tile=tile, supersample=supersample, bits=8, output=fmt, workers=workers,
                                cluster=cluster, chunk=chunk, video=video, force=force, as_json=as_json)
            return
        for name, given in (("--fps", fps != 30.0), ("--viewer-path", viewer_path is not None),
                            ("--workers", workers is not None), ("--cluster", cluster is not None),
                            ("--chunk", chunk != 8), ("--format", fmt != "png"), ("--video", video),
                            ("--force", force), ("--json", as_json)):
            if given:
                raise InputError(f"{name} applies to a sequence only: add --frames A:B[:STEP]")

        from toolkit.raster.map_input import load_map
        from toolkit.raster.reference import check_options
        from toolkit.raster.scene import load_scene

        from toolkit.cli.options import output_file

        from toolkit.raster.fragments import DEFAULT_CORNER_MODEL

        corners = DEFAULT_CORNER_MODEL if corners is None else corners
        check_options(step, hsr, corners=corners)
        culls = {"auto": "auto", "back": True, "none": False}
        if cull not in culls:
            raise InputError(f"--cull {cull!r} (allowed: {', '.join(culls)})")
        cull_back = culls[cull]
        output_file(output, "-o", (".png", ".exr"))
        output_file(timings, "--timings", (".json",))
        if repeat < 1 or repeat > 10000:
            raise InputError(f"--repeat {repeat}: out of range (allowed: 1 to 10000)")
        if tile not in (4, 8, 16):
            raise InputError(f"--tile {tile}: allowed 4, 8, 16")
        if supersample not in (1, 2, 3, 4):
            raise InputError(f"--supersample {supersample}: allowed 1, 2, 3, 4")
        e = np.asarray(_vec3(eye, "--eye"))
        wh = _size(size) if size else None
        if str(map_).lower().endswith(".exr"):
            if not Path(map_).is_file():
                raise InputError(f"--map {map_}: no such map file")
        else:
            from toolkit.projection import parse_model

            parse_model(map_)
            if wh is None:
                raise InputError(f"--map {map_!r}: a model spec needs --size WIDTHxHEIGHT")
        sc = load_scene(scene)
        dirs, valid = load_map(map_, wh)
        from toolkit.raster.map_input import subpixel_map_for

        sub = subpixel_map_for(map_, dirs, valid, supersample)
        frame_ms = []
        renderer = "numpy float64 reference"
        backend_used = "reference"
        if reference:
            if backend is not None:
                raise InputError("--backend with --reference: the reference is the float64 numpy rasterizer")
            for _ in range(repeat + (1 if repeat > 1 else 0)):
                t0 = time.perf_counter()
                from toolkit.raster.reference import rasterize_reference

                if sub is None:
                    res = rasterize_reference(sc, dirs, valid, e, step=step, hsr=hsr, corners=corners,
                                              cull_back=cull_back)
                else:
                    from toolkit.raster.result import box_resolve

                    res = box_resolve(rasterize_reference(sc, sub[0], sub[1], e, step=step, hsr=hsr, corners=corners,
                                                          cull_back=cull_back),
                                      sub[1], supersample)
                frame_ms.append(1e3 * (time.perf_counter() - t0))
        else:
            from toolkit.gl import gl_context, renderer_string
            from toolkit.raster.gl_raster import Rasterizer

            with gl_context() as ctx:
                renderer = renderer_string(ctx)
                with Rasterizer(ctx, dirs, valid, tile=tile, supersample=supersample, subpixel_map=sub,
                                backend=backend) as r:
                    backend_used = r.backend
                    n = repeat + (1 if repeat > 1 else 0)
                    for i in range(n):
                        t0 = time.perf_counter()
                        res = r.render(sc, e, step, hsr, readback=(i == n - 1), corners=corners, cull_back=cull_back)
                        frame_ms.append(1e3 * (time.perf_counter() - t0))
        steady = frame_ms[1:] if len(frame_ms) > 1 else frame_ms
        if output.suffix.lower() == ".exr":
            from toolkit.io.exr import write_exr

            c = np.asarray(res.color, dtype=np.float32)
            write_exr(output, {"R": c[..., 0], "G": c[..., 1], "B": c[..., 2],
                               "A": np.asarray(res.coverage, np.float32), "Z": np.asarray(res.depth, np.float32)},
                      attributes={"vstk.map": map_, "vstk.scene": scene, "vstk.step": step, "vstk.hsr": hsr,
                                  "vstk.corners": corners, "vstk.cull": cull})
        else:
            from toolkit.io.images import write_image

            write_image(output, np.clip(res.color, 0.0, 1.0))
        typer.echo(f"wrote {output} ({valid.shape[1]}x{valid.shape[0]}, {sc.triangle_count} triangles, "
                   f"{step}, {hsr}, {backend_used}, {np.median(steady):.1f} ms/frame)")
        if timings is not None:
            doc = {"frame_ms": steady, "median_ms": float(np.median(steady)), "renderer": renderer,
                   "triangles": sc.triangle_count, "primitives": int(res.primitives if res.primitives is not None else len(res.prims)),
                   "pixels": int(valid.size), "valid_pixels": int(valid.sum()),
                   "size": [int(valid.shape[1]), int(valid.shape[0])], "step": step, "hsr": hsr, "tile": tile,
                   "backend": backend_used, "corners": corners, "cull": cull,
                   "supersample": supersample,
                   "stages_ms": res.timings_ms}
            from toolkit.io.atomic import atomic_write_text

            atomic_write_text(timings, json.dumps(doc, indent=2))
            typer.echo(f"wrote {timings}")
