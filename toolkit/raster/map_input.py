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
