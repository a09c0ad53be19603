"""Perspective maps: the direction of every pixel of a picture, computed in row chunks."""

from __future__ import annotations

import numpy as np

from toolkit.projection.base import _size, pixel_centres
from toolkit.projection.spec import parse_model

__all__ = ["perspective_map", "CHUNK_PIXELS"]

#: pixels per chunk (bounds the temporaries at a few hundred MB whatever the map size)
CHUNK_PIXELS = 1 << 20


def perspective_map(model_or_spec, size, *, dtype=np.float64):
    """The float64 numpy reference perspective map of a model.

    Parameters
    ----------
    model_or_spec : PerspectiveModel or str
    size : (int, int)
        ``(width, height)``.
    dtype : numpy dtype, optional
        ``float64`` (the reference) or ``float32`` (halves the memory of big maps; computed in float64).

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
    dirs = np.empty((h, w, 3), dtype=dtype)
    valid = np.empty((h, w), dtype=bool)
    rows = max(1, CHUNK_PIXELS // w)
    for r0 in range(0, h, rows):
        r1 = min(h, r0 + rows)
        d, ok = model.unproject(pixel_centres((w, h), (r0, r1)), (w, h))
        dirs[r0:r1] = d
        valid[r0:r1] = ok
    return dirs, valid
