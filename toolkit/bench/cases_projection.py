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
    """Largest angle (radians) between two ``(H, W, 3)`` direction maps over ``valid`` pixels.

    ``atan2(|a x b|, a . b)`` in float64, component by component in row chunks on threads (a 4096x4096
    map would otherwise need several GB of float64 temporaries and seconds of reductions).
    """
    from toolkit.projection.maps import run_chunks

    if not valid.any():
        return 0.0
    h = valid.shape[0]
    rows = max(1, (1 << 16) // max(1, valid.shape[1]))
    worst = np.zeros(-(-h // rows))

    def chunk(r0, r1):
        ax, ay, az = (a[r0:r1, :, i].astype(np.float64) for i in range(3))
        bx, by, bz = (b[r0:r1, :, i].astype(np.float64) for i in range(3))
        cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
        ang = np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)
        m = valid[r0:r1]
        if m.any():
            worst[r0 // rows] = float(np.max(ang[m]))

    run_chunks(h, rows, chunk)
    return float(worst.max())


def _timed_map(fn, *, repeat, warmup, sync=None):
    """``(Timing, result of the last measured run)``: the accuracy columns use the map of a timed run."""
    last = {}

    def run():
        last["map"] = fn()

    t = time_it(run, repeat=repeat, warmup=warmup, sync=sync)
    return t, last["map"]


def map_generation(ctx, cfg, sizes=None) -> dict:
    """Perspective-map generation per model at 1920x1080 and 4096x4096: numpy float64 vs GL float32."""
    from toolkit.projection import parse_model, perspective_map
    from toolkit.projection.gl import gl_perspective_map

    specs = QUICK_SPECS if cfg.quick else MAP_SPECS
    if sizes is None:  # the quick run leaves out 4096x4096
        sizes = ((1920, 1080),) if cfg.quick else ((1920, 1080), (4096, 4096))
    rows = []
    for spec in specs:
        model = parse_model(spec)
        for k, size in enumerate(sizes):
            # numpy: the first size of a model is warmed up by a run of its own; a later (bigger) size
            # is warmed up by the smaller one just measured (same model and code, the caches are warm)
            t_np, (d_np, v_np) = _timed_map(lambda: perspective_map(model, size), repeat=cfg.repeat,
                                            warmup=cfg.warmup if k == 0 else 0)
            # GL: a warm-up run at every size (it compiles the program specialized to this size's parameters)
            t_gl, (d_gl, v_gl) = _timed_map(lambda: gl_perspective_map(ctx, model, size), repeat=cfg.repeat,
                                            warmup=cfg.warmup, sync=ctx.finish)
            both = v_np & v_gl
            rows.append({
                "model": spec, "size": f"{size[0]}x{size[1]}",
                "numpy ms": t_np.median_ms, "numpy min–max": f"{t_np.min_ms:.0f}–{t_np.max_ms:.0f}",
                "GL ms": t_gl.median_ms, "GL min–max": f"{t_gl.min_ms:.1f}–{t_gl.max_ms:.1f}",
                "valid %": 100.0 * float(v_np.mean()),
                "mask disagreement px": int(np.count_nonzero(v_np != v_gl)),
                "max GL–numpy angle (rad)": _angle_error(d_np, d_gl, both),
                "runs": f"{len(t_np.runs_ms)}/{len(t_gl.runs_ms)}",
            })
            del d_np, d_gl, v_np, v_gl, both
    from toolkit.projection.maps import thread_count

    threads = thread_count()
    return {
        "id": "projection",
        "title": "Perspective-map generation (numpy float64 vs GL float32)",
        "intro": "Time to fill one perspective map (unit direction + validity per pixel). numpy computes row "
                 f"chunks on {threads} thread(s) (one per core); the GL time includes the compute dispatch and "
                 "the download into the numpy arrays (big maps use a program compiled for the model and its "
                 "parameters, made in the warm-up run). Warm-up: one run before the measured runs, except "
                 "that numpy at 4096x4096 is warmed up by the same model at 1920x1080 measured just before. "
                 "The accuracy columns compare the maps of the last measured runs: the float32 GPU path "
                 "against the float64 reference.",
        "columns": ["model", "size", "numpy ms", "numpy min–max", "GL ms", "GL min–max", "valid %",
                    "mask disagreement px", "max GL–numpy angle (rad)", "runs"],
        "rows": rows,
    }


def _test_picture(w: int, h: int) -> np.ndarray:
    """An equirect picture with detail at every scale: a checkerboard, a chirp and a little noise.

    The checkerboard and the chirp are separable (computed per column and per row, then broadcast);
    the noise is one float64 normal per pixel, as before, so the picture does not depend on the path.
    """
    rng = np.random.default_rng(7)
    x = (np.arange(w) + 0.5) / w
    y = (np.arange(h) + 0.5) / h
    sx = np.sin(2 * np.pi * 64 * x)
    sy = np.sin(2 * np.pi * 32 * y)
    chirp = 0.25 * np.sin(2 * np.pi * (200 * x ** 2))
    base = (0.5 + 0.25 * np.sign(sy[:, None] * sx[None, :])) + chirp[None, :]  # (h, w) float64
    noise = rng.standard_normal((h, w, 1))
    img = np.empty((h, w, 3), dtype=np.float32)
    for c, gain in enumerate((1.0, 0.8, 0.6)):
        ch = base * gain
        ch += 0.02 * noise[..., 0]
        np.clip(ch, 0, 1, out=ch)
        img[..., c] = ch
    return img


def convert_filters(ctx, cfg, src_size=None, size=None, acc_size=None) -> dict:
    """``vstk convert`` filters: ms per frame at 4096x4096 and error vs a 4x4-supersampled reference."""
    import time as _time

    from toolkit.projection.convert import Resampler

    src, dst = "equirect", "fisheye:fov=180"
    src_size = src_size or ((2048, 1024) if cfg.quick else (8192, 4096))
    size = size or ((1024, 1024) if cfg.quick else (4096, 4096))
    acc_size = acc_size or ((256, 256) if cfg.quick else (1024, 1024))
    img = _test_picture(*src_size)

    def plan(filt, out_size):
        t0 = _time.perf_counter()
        rs = Resampler(src, src_size, dst, out_size, filt)
        return rs, 1e3 * (_time.perf_counter() - t0)

    # reference at acc_size: bilinear at 4x4 samples per output pixel, box-filtered. At the default
    # sizes its resampler is the timed bilinear one (acc_size * 4 == size): made and applied once.
    ss = 4
    ref_size = (acc_size[0] * ss, acc_size[1] * ss)
    ref_rs, ref_setup_ms = plan("bilinear", ref_size)
    big = ref_rs.apply(img).astype(np.float64)
    ref = big.reshape(acc_size[1], ss, acc_size[0], ss, 3).mean(axis=(1, 3))
    ref_cov = ref_rs.valid.reshape(acc_size[1], ss, acc_size[0], ss).mean(axis=(1, 3))
    del big
    if ref_size != tuple(size):
        del ref_rs
    rows = []
    for filt in ("nearest", "bilinear", "bicubic", "aa"):
        # accuracy first: this filter's run at acc_size is also the warm-up of its timed runs
        rs_a = Resampler(src, src_size, dst, acc_size, filt)
        out = rs_a.apply(img).astype(np.float64)
        m = (ref_cov == 1.0) & rs_a.valid
        err = out[m] - ref[m]
        mse = float(np.mean(err ** 2))
        del rs_a, out
        if filt == "bilinear" and ref_size == tuple(size):
            rs, setup_ms = ref_rs, ref_setup_ms
        else:
            rs, setup_ms = plan(filt, size)
        t = time_it(lambda: rs.apply(img), repeat=cfg.repeat, warmup=0)
        del rs
        rows.append({
            "filter": filt, "ms per frame": t.median_ms, "min–max": f"{t.min_ms:.0f}–{t.max_ms:.0f}",
            "setup ms (once)": setup_ms,
            "PSNR vs 4x4-supersampled (dB)": 10 * np.log10(1.0 / max(mse, 1e-12)),
            "mean abs error": float(np.mean(np.abs(err))),
            "runs": len(t.runs_ms),
        })
    return {
        "id": "convert",
        "title": f"Picture conversion filters ({src} {src_size[0]}x{src_size[1]} -> {dst})",
        "intro": f"CPU conversion through the two models (eq. 26, cv2.remap). Time per frame at {size[0]}x{size[1]} "
                 "with the resampling plan made once ('setup', source coordinates in float64 on one thread "
                 f"per core). The {src_size[0]}x{src_size[1]} source has about the pixel size of the output "
                 "(0.044° at the full size: the matched source for a 180° fisheye of that width). Accuracy at "
                 f"{acc_size[0]}x{acc_size[1]} against bilinear sampling at 4x4 samples per output pixel, "
                 "box-filtered; each filter's run at that size is also the warm-up of its timed runs (the "
                 "bilinear reference at 4x4 x the accuracy size is the timed bilinear plan, applied once "
                 "before). 'aa' supersamples by the map's local derivative.",
        "columns": ["filter", "ms per frame", "min–max", "setup ms (once)", "PSNR vs 4x4-supersampled (dB)",
                    "mean abs error", "runs"],
        "rows": rows,
    }
