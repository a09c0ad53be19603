"""The result of rasterizing one frame into one perspective map."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class RasterResult:
    """One frame.

    color : (H, W, 3)
        Linear RGB premultiplied by coverage (colour over black).
    coverage : (H, W)
        In [0, 1] (``hsr="sum"``: the plain sum of masks, may exceed 1).
    depth : (H, W)
        Distance ``r`` from the eye along the pixel's direction, metres; 0 where nothing is covered.
    prim_id : (H, W) int
        Index into ``prims`` of the winning (depth) or largest contributing fragment; -1 where none.
    bary : (H, W, 3)
        Barycentrics ``(b_A, b_B, b_C)`` of that fragment (triangles), relative to ``prims.pos``.
    prims : toolkit.raster.primitives.Primitives or None
        The primitives of the frame, in the order ``prim_id`` indexes.
    timings_ms : dict
        Per-stage wall times (GL path).
    """

    color: np.ndarray
    coverage: np.ndarray
    depth: np.ndarray
    prim_id: np.ndarray | None = None
    bary: np.ndarray | None = None
    prims: object = None
    timings_ms: dict = dataclasses.field(default_factory=dict)
