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


def box_resolve(res: RasterResult, sample_valid: np.ndarray, n: int) -> RasterResult:
    """Box-filter a frame rendered into a supersampled map (:func:`toolkit.raster.map_input.supersampled_map`).

    Every ``n x n`` block becomes one pixel: colour and coverage are the means over the block's valid
    sub-samples (as a ray caster with ``n x n`` samples per pixel counts them), depth the mean over its
    covered sub-samples; ``prim_id``/``bary`` come from the sub-sample with the largest coverage.
    ``sample_valid (n H, n W) bool``.
    """
    H, W = sample_valid.shape[0] // n, sample_valid.shape[1] // n

    def blocks(a):
        a = np.asarray(a)
        return a.reshape(H, n, W, n, *a.shape[2:]).swapaxes(1, 2).reshape(H, W, n * n, *a.shape[2:])

    v = blocks(sample_valid)
    nv = np.maximum(v.sum(axis=2), 1)
    cov = blocks(np.where(sample_valid, res.coverage, 0.0))
    col = blocks(np.where(sample_valid[..., None], res.color, 0.0))
    dep = blocks(np.where(sample_valid, res.depth, 0.0))
    hit = cov > 0
    nh = hit.sum(axis=2)
    out = RasterResult(
        color=(col.sum(axis=2) / nv[..., None]).astype(np.float32),
        coverage=(cov.sum(axis=2) / nv).astype(np.float32),
        depth=np.where(nh > 0, (dep * hit).sum(axis=2) / np.maximum(nh, 1), 0.0).astype(np.float32),
        prims=res.prims, timings_ms=dict(res.timings_ms))
    if res.prim_id is not None:
        best = np.argmax(cov, axis=2)[..., None]
        out.prim_id = np.take_along_axis(blocks(res.prim_id), best, axis=2)[..., 0]
        out.bary = np.take_along_axis(blocks(res.bary), best[..., None], axis=2)[:, :, 0]
    return out
