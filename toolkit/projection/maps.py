"""Perspective maps: the direction of every pixel of a picture, computed in row chunks."""

from __future__ import annotations

import numpy as np

from toolkit.projection.base import _size, pixel_centres, small_pages
from toolkit.projection.spec import parse_model

__all__ = ["perspective_map", "write_map", "read_map", "run_chunks", "thread_count", "CHUNK_PIXELS",
           "THREADS", "run_together", "PARALLEL_ITEMS"]

#: pixels per chunk: small enough that the temporaries of one chunk stay in the CPU caches (a third
#: less time than 1M-pixel chunks at 4096x4096), large enough that the Python overhead is small
CHUNK_PIXELS = 1 << 16
#: worker threads of :func:`run_chunks` (perspective maps, conversion plans); None: one per CPU core
THREADS = None
#: from this many pixels (or rays) on, independent whole-array passes go on threads (:func:`run_together`,
#: the bake's ray parts); below it a thread costs about what it saves
PARALLEL_ITEMS = 1 << 17


def perspective_map(model_or_spec, size, *, dtype=np.float64, threads=None):
    """The float64 numpy reference perspective map of a model.

    Parameters
    ----------
    model_or_spec : PerspectiveModel or str
    size : (int, int)
        ``(width, height)``.
    dtype : numpy dtype, optional
        ``float64`` (the reference) or ``float32`` (halves the memory of big maps; computed in float64).
    threads : int, optional
        Row chunks computed at once (default :data:`THREADS`, else the number of CPU cores). Every pixel
        is computed on its own, so the result does not depend on it.

    Returns
    -------
    dirs : (H, W, 3) dtype
        Unit directions (OpenCV camera frame), 0 where invalid.
    valid : (H, W) bool

    Examples
    --------
    >>> d, ok = perspective_map("equirect", (8, 4))
    >>> d.shape, bool(ok.all())
    ((4, 8, 3), True)
    """
    model = parse_model(model_or_spec)
    w, h = _size(size)
    with small_pages():
        dirs = np.empty((h, w, 3), dtype=dtype)
        valid = np.empty((h, w), dtype=bool)
        rows = max(1, CHUNK_PIXELS // w)

        def chunk(r0, r1):
            d, ok = model.unproject(pixel_centres((w, h), (r0, r1)), (w, h))
            dirs[r0:r1] = d
            valid[r0:r1] = ok

        run_chunks(h, rows, chunk, threads)
    return dirs, valid


def run_chunks(count: int, step: int, fn, threads=None) -> None:
    """Call ``fn(i0, i1)`` for ``[i0, i1)`` covering ``range(count)`` in steps of ``step``, on threads.

    ``threads`` (default :data:`THREADS`, else one per CPU core) workers run the chunks; numpy releases
    the GIL in its loops, so chunks of element-wise work run in parallel. ``fn`` writes its own slice
    of preallocated outputs; the first exception of a chunk is re-raised.
    """
    step = max(1, int(step))
    starts = range(0, count, step)
    n = min(thread_count(threads), len(starts))
    if n == 1:
        for i0 in starts:
            fn(i0, min(count, i0 + step))
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=n) as pool:
        for fut in [pool.submit(fn, i0, min(count, i0 + step)) for i0 in starts]:
            fut.result()


def run_together(*calls, threads=None) -> list:
    """Call the zero-argument ``calls`` at once on threads (the last one on this thread) and return
    their results in order; with one thread (:func:`thread_count`), in turn.

    For independent numpy work on whole arrays (which runs without the GIL): a 1920x1080 bake's
    footprint Jacobian along each axis and its k-d tree. The first exception is re-raised.
    """
    n = min(thread_count(threads), len(calls))
    if n <= 1:
        return [c() for c in calls]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=n - 1) as pool:
        futures = [pool.submit(c) for c in calls[:-1]]
        last = calls[-1]()
        return [f.result() for f in futures] + [last]


def thread_count(threads=None) -> int:
    """Worker threads :func:`run_chunks` uses: ``threads``, else :data:`THREADS`, else the CPU cores."""
    import os

    n = threads if threads is not None else (THREADS if THREADS is not None else (os.cpu_count() or 1))
    return max(1, int(n))


def write_map(path, dirs, valid, spec: str = "") -> None:
    """Write a perspective map as EXR: float32 R, G, B = direction x, y, z, A = validity (0/1 or coverage).

    Parameters
    ----------
    path : path-like
        ``.exr`` file (written atomically).
    dirs : (H, W, 3) float
    valid : (H, W) bool or float coverage in [0, 1]
    spec : str
        The model spec, stored in the header attribute ``vstk.model``.
    """
    from pathlib import Path

    from toolkit.errors import InputError
    from toolkit.io import write_exr

    if Path(path).suffix.lower() != ".exr":
        raise InputError(f"{path}: a perspective map is written as .exr")
    d = np.asarray(dirs, dtype=np.float32)
    a = np.asarray(valid, dtype=np.float32)
    d = np.where((a > 0)[..., None] & np.isfinite(d), d, np.float32(0))
    write_exr(path, {"R": d[..., 0], "G": d[..., 1], "B": d[..., 2], "A": a},
              attributes={"vstk.model": spec, "vstk.frame": "opencv camera: +X right, +Y down, +Z forward"})


def read_map(path):
    """Read a perspective map EXR written by :func:`write_map` (or any R, G, B, A EXR).

    Returns
    -------
    dirs : (H, W, 3) float32
        0 where invalid.
    valid : (H, W) bool
        ``A > 0.5``.
    """
    from toolkit.errors import InputError
    from toolkit.io import read_exr

    ch = read_exr(path)
    missing = [c for c in "RGBA" if c not in ch]
    if missing:
        raise InputError(f"{path}: a perspective map needs channels R, G, B, A (missing: {', '.join(missing)})")
    valid = ch["A"] > 0.5
    dirs = np.stack([ch["R"], ch["G"], ch["B"]], axis=-1)
    return np.where(valid[..., None], dirs, np.float32(0)), valid
