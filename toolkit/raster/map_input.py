"""Perspective maps for the rasterizer: from a model spec (``toolkit.projection``) or an EXR file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from toolkit.errors import InputError


def load_map(spec_or_exr: str, size: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(dirs (H, W, 3) float64, valid (H, W) bool)`` from an EXR map (R, G, B = direction, A = valid)
    or a perspective-model spec such as ``fisheye:fov=180`` (then ``size = (width, height)`` is needed).

    Directions are renormalized; pixels with A < 0.5, a non-finite or a zero direction are invalid.
    """
    if str(spec_or_exr).lower().endswith(".exr"):
        from toolkit.io.exr import read_exr

        ch = read_exr(Path(spec_or_exr))
        missing = [c for c in "RGB" if c not in ch]
        if missing:
            raise InputError(f"{spec_or_exr}: a perspective map needs channels R, G, B (A optional); missing {missing}")
        d = np.stack([ch["R"], ch["G"], ch["B"]], axis=-1).astype(np.float64)
        a = ch["A"] if "A" in ch else np.ones(d.shape[:2], np.float32)
        if size is not None and tuple(size) != (d.shape[1], d.shape[0]):
            raise InputError(f"--size {size[0]}x{size[1]} differs from the EXR map's {d.shape[1]}x{d.shape[0]}")
    else:
        if size is None:
            raise InputError(f"--map {spec_or_exr!r}: a model spec needs --size WIDTHxHEIGHT")
        from toolkit.projection import perspective_map

        d, a = perspective_map(spec_or_exr, size)
        d = np.asarray(d, dtype=np.float64)
    n = np.linalg.norm(np.where(np.isfinite(d), d, 0.0), axis=-1)
    valid = (np.asarray(a) >= 0.5) & np.isfinite(d).all(axis=-1) & (n > 0.5)
    d = np.where(valid[..., None], d / np.where(valid, n, 1.0)[..., None], 0.0)
    return d, valid


def interpolate_dirs(dirs: np.ndarray, valid: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Directions of a map at fractional pixel positions, bilinear and renormalized.

    ``x, y`` (any equal shapes ``S``) are in pixel units with pixel ``(i, j)``'s centre at ``(i, j)``;
    up to half a pixel beyond the outer pixel centres the map is extrapolated linearly from the last
    two. A position is valid when its four neighbouring pixels are. For maps with no analytic model
    (baked maps); returns ``dirs S + (3,) float64`` and ``valid S bool``.
    """
    h, w = valid.shape
    x = np.clip(np.asarray(x, dtype=np.float64), -0.5, w - 0.5)
    y = np.clip(np.asarray(y, dtype=np.float64), -0.5, h - 0.5)
    x0 = np.clip(np.floor(x).astype(int), 0, max(w - 2, 0))
    y0 = np.clip(np.floor(y).astype(int), 0, max(h - 2, 0))
    x1 = np.minimum(x0 + 1, w - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]
    d = (dirs[y0, x0] * (1 - fx) * (1 - fy) + dirs[y0, x1] * fx * (1 - fy)
         + dirs[y1, x0] * (1 - fx) * fy + dirs[y1, x1] * fx * fy)
    ok = valid[y0, x0] & valid[y0, x1] & valid[y1, x0] & valid[y1, x1]
    n = np.linalg.norm(d, axis=-1)
    ok &= n > 1e-12
    return np.where(ok[..., None], d / np.where(ok, n, 1.0)[..., None], 0.0), ok


def supersampled_map(dirs: np.ndarray, valid: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """An ``(n H, n W)`` map whose ``n x n`` blocks are the sub-pixel grid of each pixel of ``(dirs, valid)``.

    Sub-sample ``(j, i)`` of pixel ``(y, x)`` sits at ``(x + (i + 0.5) / n - 0.5, y + (j + 0.5) / n - 0.5)``
    (bilinear in the map, :func:`interpolate_dirs`). Sub-samples of a valid pixel whose bilinear
    neighbours are not all valid (the rim of the map) take the pixel's own direction, so every valid
    pixel keeps its ``n x n`` samples. ``n = 1`` returns the map itself.
    """
    if n == 1:
        return dirs, valid
    h, w = valid.shape
    g = (np.arange(n) + 0.5) / n - 0.5
    yy = (np.arange(h)[:, None] + g[None, :]).reshape(-1)
    xx = (np.arange(w)[:, None] + g[None, :]).reshape(-1)
    X, Y = np.meshgrid(xx, yy)
    d, ok = interpolate_dirs(dirs, valid, X, Y)
    pix_ok = np.repeat(np.repeat(valid, n, axis=0), n, axis=1)
    own = np.repeat(np.repeat(dirs, n, axis=0), n, axis=1)
    d = np.where((ok & pix_ok)[..., None], d, np.where(pix_ok[..., None], own, 0.0))
    return d, pix_ok
