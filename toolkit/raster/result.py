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
        The primitives of the frame, in the order ``prim_id`` indexes (None where the GPU set up the
        triangles: ``prim_id`` then indexes the GPU's records, the meshes' faces in order, then the
        CPU's primitives).
    primitives : int or None
        How many primitives were drawn (after culling).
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
    primitives: int | None = None


class GLRasterResult(RasterResult):
    """A GL frame whose ``prim_id`` and ``bary`` are unpacked from the downloaded fragment record on first
    use (a frame that only needs colour, coverage and depth does not pay for them: about 40 ms per
    1280x720 frame on the benchmark VM).

    fragment : (H, W, 4) float32
        ``(r, prim id, b_A, b_B)`` per pixel as ``raster.comp`` writes it (id -1: no fragment).
    """

    def __init__(self, color, coverage, depth, fragment, prims=None, timings_ms=None, primitives=None):
        self._fragment = fragment
        self._prim_id = self._bary = None
        super().__init__(color=color, coverage=coverage, depth=depth, prims=prims, timings_ms=timings_ms or {},
                         primitives=primitives)

    def _unpack(self) -> None:
        from toolkit.projection.base import small_pages

        f = self._fragment
        with small_pages():  # fresh arrays of several MB: 4 KB pages (see small_pages)
            pid = f[..., 1].astype(np.int64)
            bary = np.empty(f.shape[:-1] + (3,), np.float32)
        bary[..., :2] = f[..., 2:4]
        np.subtract(1.0, bary[..., 0] + bary[..., 1], out=bary[..., 2])
        bary[pid < 0] = 0.0
        self._prim_id, self._bary = pid, bary

    @property
    def prim_id(self):
        if self._prim_id is None and self._fragment is not None:
            self._unpack()
        return self._prim_id

    @prim_id.setter
    def prim_id(self, value):
        self._prim_id = value

    @property
    def bary(self):
        if self._bary is None and self._fragment is not None:
            self._unpack()
        return self._bary

    @bary.setter
    def bary(self, value):
        self._bary = value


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
        prims=res.prims, timings_ms=dict(res.timings_ms), primitives=res.primitives)
    if res.prim_id is not None:
        best = np.argmax(cov, axis=2)[..., None]
        out.prim_id = np.take_along_axis(blocks(res.prim_id), best, axis=2)[..., 0]
        out.bary = np.take_along_axis(blocks(res.bary), best[..., None], axis=2)[:, :, 0]
    return out
