"""Tile bounding cones of a perspective map and the cone-against-cap overlap test.

Per tile of ``tile x tile`` pixels (computed once per map): the axis ``normalize(sum of the tile's
valid directions)``, the half-angle ``max angle(axis, G)`` and the tile's largest pixel angle (the
margin for the steps' ramps). A tile without valid pixels gets half-angle -1 (never overlaps); a
tile whose directions spread over more than a hemisphere gets pi (always overlaps). Works for every
map kind, analytic or baked, since it only reads the directions.

GLSL twin: ``shaders/raster/binning.glsl``. The coarse level is binned here in numpy (ordered lists);
the fine level on the GPU (``bin_fine.comp``).
"""

from __future__ import annotations

import numpy as np


MARGIN_PX = 3.5  # ramp margin around a cap, in pixels (pstep's half pixel and the no-miter guard of 3)
MARGIN_MITER_PX = 1.5  # with the miter test every mask ends half a pixel outside the cap


def tile_cones(dirs: np.ndarray, valid: np.ndarray, tile: int, dgx: np.ndarray, dgy: np.ndarray,
               margin_px: float = MARGIN_PX) -> np.ndarray:
    """Bounding cones of the map's tiles, widened by ``margin_px`` of the tile's largest pixel angle.

    Parameters
    ----------
    dirs : (H, W, 3) float64
    valid : (H, W) bool
    tile : int
        Tile size in pixels.
    dgx, dgy : (H, W, 3) float64
        Map derivatives (:func:`toolkit.raster.steps.map_derivatives`).

    Returns
    -------
    (ty, tx, 2, 4) float64
        ``[..., 0] = (axis, half_angle_rad)`` (-1: no valid pixel; pi: spread over a hemisphere),
        ``[..., 1] = (cos, sin of the half-angle, max pixel angle, 0)``; ``ty = ceil(H / tile)``,
        ``tx = ceil(W / tile)``.
    """
    H, W = valid.shape
    ty, tx = -(-H // tile), -(-W // tile)
    ph, pw = ty * tile - H, tx * tile - W
    g = np.pad(np.asarray(dirs, dtype=np.float64), ((0, ph), (0, pw), (0, 0)))
    v = np.pad(np.asarray(valid, dtype=bool), ((0, ph), (0, pw)))
    pa = np.sqrt(np.maximum(np.sum(dgx ** 2, -1), np.sum(dgy ** 2, -1)))
    pa = np.pad(pa, ((0, ph), (0, pw)))
    g = g.reshape(ty, tile, tx, tile, 3).transpose(0, 2, 1, 3, 4).reshape(ty, tx, tile * tile, 3)
    v = v.reshape(ty, tile, tx, tile).transpose(0, 2, 1, 3).reshape(ty, tx, tile * tile)
    pa = pa.reshape(ty, tile, tx, tile).transpose(0, 2, 1, 3).reshape(ty, tx, tile * tile)
    s = (g * v[..., None]).sum(axis=2)
    ls = np.linalg.norm(s, axis=-1)
    cnt = v.sum(axis=2)
    axis = s / np.where(ls > 0, ls, 1.0)[..., None]
    cosang = np.where(v, np.einsum("abkc,abc->abk", g, axis), 1.0)
    pmax = np.where(v, pa, 0.0).max(axis=2)
    ang = np.arccos(np.clip(cosang.min(axis=2), -1.0, 1.0)) + 1e-6 + margin_px * pmax
    spread = (ls <= 1e-6 * np.maximum(cnt, 1)) | (ang >= np.pi / 2)
    ang = np.where(spread, np.pi, ang)
    ang = np.where(cnt == 0, -1.0, ang)
    out = np.zeros((ty, tx, 2, 4))
    out[..., 0, :3] = axis
    out[..., 0, 3] = ang
    out[..., 1, 0] = np.cos(np.clip(ang, 0.0, np.pi))
    out[..., 1, 1] = np.sin(np.clip(ang, 0.0, np.pi))
    out[..., 1, 2] = pmax
    return out


def prim_bins(prims, pixel_angle: float) -> np.ndarray:
    """Binning records ``(P, 4)``: ``(cos b, sin b, b, 0)`` with ``b`` the cap angle widened by half a
    line width of ``pixel_angle`` (the map's largest pixel angle)."""
    b = np.arccos(np.clip(prims.cap[:, 3], -1.0, 1.0)) + 0.5 * prims.width * pixel_angle
    b = np.minimum(b, np.pi)
    return np.stack([np.cos(b), np.sin(b), b, np.zeros_like(b)], axis=1)


def cone_cap_overlap(cones: np.ndarray, cap_axes: np.ndarray, bins: np.ndarray) -> np.ndarray:
    """Can a primitive's cap meet a tile's cone? numpy twin of ``vs_cone_cap_overlap``.

    ``cones (T, 2, 4)`` from :func:`tile_cones`, ``cap_axes (P, 3)``, ``bins (P, 4)`` from
    :func:`prim_bins` -> ``(T, P)`` bool.
    """
    g = cones[:, 0, 3][:, None]
    thr = cones[:, 1, 0][:, None] * bins[None, :, 0] - cones[:, 1, 1][:, None] * bins[None, :, 1]
    d = cones[:, 0, :3] @ cap_axes.T
    ok = (g + bins[None, :, 2] >= np.pi) | (d >= thr - 1e-6)
    return ok & (g >= 0)


def coarse_lists(cones: np.ndarray, cap_axes: np.ndarray, bins: np.ndarray, chunk_elems: int = 1 << 23):
    """Ordered per-tile primitive lists: ``(offsets (T + 1,) int32, indices (N,) int32)``; tile ``t``
    holds ``indices[offsets[t]:offsets[t + 1]]`` in increasing primitive order.

    Vectorised over (tile, primitive) pairs in float32 with a conservative slack (1e-5 on the cosine),
    in chunks of tiles so that the pairs come out grouped by tile and ordered by primitive.
    """
    T, P = len(cones), len(cap_axes)
    if P == 0 or T == 0:
        return np.zeros(T + 1, np.int32), np.zeros(0, np.int32)
    ax = np.ascontiguousarray(cap_axes, dtype=np.float32)
    cb, sb, ab = (np.asarray(bins[:, k], dtype=np.float32) for k in range(3))
    counts, idx = [], []
    step = max(1, chunk_elems // P)
    for t0 in range(0, T, step):
        c = cones[t0:t0 + step]
        g = c[:, 0, 3].astype(np.float32)[:, None]
        d = c[:, 0, :3].astype(np.float32) @ ax.T
        d -= c[:, 1, 0].astype(np.float32)[:, None] * cb
        d += c[:, 1, 1].astype(np.float32)[:, None] * sb
        ok = (d >= -1e-5) | (g + ab >= np.float32(np.pi))
        ok &= g >= 0
        counts.append(ok.sum(axis=1))
        idx.append(np.nonzero(ok)[1].astype(np.int32))
    counts = np.concatenate(counts)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    return offsets, np.concatenate(idx)
