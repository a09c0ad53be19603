"""Benchmark cases of the projection stage: map generation (numpy vs GL) and picture conversion filters."""

from __future__ import annotations

import numpy as np

from toolkit.bench.runner import time_it

MAP_SPECS = (
    "rectilinear:fov=90",
    "fisheye:fov=180",
    "universal:fov=270,k=0.32,l=0.62,s=0.86",
    "equirect",
    "dome:compression=0,tilt=30",
    "panorama:fov=180,height=1.2",
    "cubemap",
)
QUICK_SPECS = ("fisheye:fov=180", "universal:fov=270,k=0.32,l=0.62,s=0.86")


def _angle_error(a: np.ndarray, b: np.ndarray, valid: np.ndarray) -> float:
    """Largest angle (radians) between two direction maps over ``valid`` pixels."""
    if not valid.any():
        return 0.0
    a = a[valid].astype(np.float64)
    b = b[valid].astype(np.float64)
    cross = np.linalg.norm(np.cross(a, b), axis=-1)
    dot = np.sum(a * b, axis=-1)
    return float(np.max(np.arctan2(cross, dot)))


def map_generation(ctx, cfg, sizes=None) -> dict:
    """Perspective-map generation per model at 1920x1080 and 4096x4096: numpy float64 vs GL float32."""
    from toolkit.projection import parse_model, perspective_map
    from toolkit.projection.gl import gl_perspective_map

    specs = QUICK_SPECS if cfg.quick else MAP_SPECS
    if sizes is None:  # the quick run leaves out 4096x4096 (seconds per map on 2 cores)
        sizes = ((1920, 1080),) if cfg.quick else ((1920, 1080), (4096, 4096))
    rows = []
    for spec in specs:
        model = parse_model(spec)
        for size in sizes:
            big = size[0] * size[1] > 4e6
            rep = cfg.repeat
            t_np = time_it(lambda: perspective_map(model, size), repeat=rep, warmup=0 if big else cfg.warmup,
                           budget_s=20 if big else None)
            t_gl = time_it(lambda: gl_perspective_map(ctx, model, size), repeat=cfg.repeat, warmup=cfg.warmup,
                           sync=ctx.finish)
            d_np, v_np = perspective_map(model, size)
            d_gl, v_gl = gl_perspective_map(ctx, model, size)
            both = v_np & v_gl
            rows.append({
                "model": spec, "size": f"{size[0]}x{size[1]}",
                "numpy ms": t_np.median_ms, "numpy min–max": f"{t_np.min_ms:.0f}–{t_np.max_ms:.0f}",
                "GL ms": t_gl.median_ms, "GL min–max": f"{t_gl.min_ms:.1f}–{t_gl.max_ms:.1f}",
                "valid %": 100.0 * float(v_np.mean()),
                "mask disagreement px": int(np.sum(v_np != v_gl)),
                "max GL–numpy angle (rad)": _angle_error(d_np, d_gl, both),
                "runs": f"{len(t_np.runs_ms)}/{len(t_gl.runs_ms)}",
            })
            del d_np, d_gl
    return {
        "id": "projection",
        "title": "Perspective-map generation (numpy float64 vs GL float32)",
        "intro": "Time to fill one perspective map (unit direction + validity per pixel). The GL time includes "
                 "the compute dispatch and the download to numpy; the last column is the accuracy that the "
                 "float32 GPU path costs against the float64 reference.",
        "columns": ["model", "size", "numpy ms", "numpy min–max", "GL ms", "GL min–max", "valid %",
                    "mask disagreement px", "max GL–numpy angle (rad)", "runs"],
        "rows": rows,
    }


def _test_picture(w: int, h: int) -> np.ndarray:
    """An equirect picture with detail at every scale: a checkerboard, a chirp and a little noise."""
    rng = np.random.default_rng(7)
    x = (np.arange(w) + 0.5) / w
    y = (np.arange(h) + 0.5) / h
    xx, yy = np.meshgrid(x, y)
    img = 0.5 + 0.25 * np.sign(np.sin(2 * np.pi * 64 * xx) * np.sin(2 * np.pi * 32 * yy))
    img = img + 0.25 * np.sin(2 * np.pi * (200 * xx ** 2))
    img = img[..., None] * np.array([1.0, 0.8, 0.6]) + 0.02 * rng.standard_normal((h, w, 1))
    return np.clip(img, 0, 1).astype(np.float32)


def convert_filters(ctx, cfg, src_size=None, size=None, acc_size=None) -> dict:
    """``vstk convert`` filters: ms per frame at 4096x4096 and error vs a 4x4-supersampled reference."""
    from toolkit.projection.convert import Resampler

    src, dst = "equirect", "fisheye:fov=180"
    src_size = src_size or ((2048, 1024) if cfg.quick else (8192, 4096))
    size = size or ((1024, 1024) if cfg.quick else (4096, 4096))
    acc_size = acc_size or ((256, 256) if cfg.quick else (1024, 1024))
    img = _test_picture(*src_size)
    # reference at acc_size: bilinear at 4x4 samples per output pixel, box-filtered
    ss = 4
    ref_rs = Resampler(src, src_size, dst, (acc_size[0] * ss, acc_size[1] * ss), "bilinear")
    big = ref_rs.apply(img).astype(np.float64)
    ref = big.reshape(acc_size[1], ss, acc_size[0], ss, 3).mean(axis=(1, 3))
    ref_cov = ref_rs.valid.reshape(acc_size[1], ss, acc_size[0], ss).mean(axis=(1, 3))
    del big
    rows = []
    for filt in ("nearest", "bilinear", "bicubic", "aa"):
        import time as _time

        t0 = _time.perf_counter()
        rs = Resampler(src, src_size, dst, size, filt)
        setup_ms = 1e3 * (_time.perf_counter() - t0)
        t = time_it(lambda: rs.apply(img), repeat=cfg.repeat, warmup=1, budget_s=60)
        del rs
        rs_a = Resampler(src, src_size, dst, acc_size, filt)
        out = rs_a.apply(img).astype(np.float64)
        m = (ref_cov == 1.0) & rs_a.valid
        err = out[m] - ref[m]
        mse = float(np.mean(err ** 2))
        rows.append({
            "filter": filt, "ms per frame": t.median_ms, "min–max": f"{t.min_ms:.0f}–{t.max_ms:.0f}",
            "setup ms (once)": setup_ms,
            "PSNR vs 4x4-supersampled (dB)": 10 * np.log10(1.0 / max(mse, 1e-12)),
            "mean abs error": float(np.mean(np.abs(err))),
        })
    return {
        "id": "convert",
        "title": f"Picture conversion filters ({src} {src_size[0]}x{src_size[1]} -> {dst})",
        "intro": f"CPU conversion through the two models (eq. 26, cv2.remap). Time per frame at {size[0]}x{size[1]} "
                 "with the resampling plan made once ('setup'); accuracy at "
                 f"{acc_size[0]}x{acc_size[1]} against bilinear sampling at 4x4 samples per output pixel, box-filtered. "
                 "'aa' supersamples by the map's local derivative.",
        "columns": ["filter", "ms per frame", "min–max", "setup ms (once)", "PSNR vs 4x4-supersampled (dB)",
                    "mean abs error"],
        "rows": rows,
    }
