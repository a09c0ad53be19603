"""Tile bounding cones of a perspective map and the cone-against-cap overlap test.

Per tile of ``tile x tile`` pixels (computed once per map): the axis ``normalize(sum of the tile's
valid directions)``, the half-angle ``max angle(axis, G)`` and the tile's largest pixel angle (the
margin for the steps' ramps). A tile without valid pixels gets half-angle -1 (never overlaps); a
tile whose directions spread over more than a hemisphere gets pi (always overlaps). Works for every
map kind, analytic or baked, since it only reads the directions.

GLSL twin: ``shaders/raster/binning.glsl``.
"""

from __future__ import annotations

import numpy as np


def tile_cones(dirs: np.ndarray, valid: np.ndarray, tile: int, dgx: np.ndarray, dgy: np.ndarray) -> np.ndarray:
    """Bounding cones of the map's tiles.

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
        ``[..., 0] = (axis, half_angle_rad)``, ``[..., 1] = (max_pixel_angle_rad, 0, 0, 0)``;
        ``ty = ceil(H / tile)``, ``tx = ceil(W / tile)``.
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
    gv = g * v[..., None]
    s = gv.sum(axis=2)
    ls = np.linalg.norm(s, axis=-1)
    cnt = v.sum(axis=2)
    axis = s / np.where(ls > 0, ls, 1.0)[..., None]
    cosang = np.einsum("abkc,abc->abk", g, axis)
    cosang = np.where(v, cosang, 1.0)
    ang = np.arccos(np.clip(cosang.min(axis=2), -1.0, 1.0)) + 1e-6
    spread = (ls <= 1e-6 * np.maximum(cnt, 1)) | (ang >= np.pi / 2)
    ang = np.where(spread, np.pi, ang)
    ang = np.where(cnt == 0, -1.0, ang)
    out = np.zeros((ty, tx, 2, 4))
    out[..., 0, :3] = axis
    out[..., 0, 3] = ang
    out[..., 1, 0] = np.where(v, pa, 0.0).max(axis=2)
    return out


def cone_cap_overlap(cones: np.ndarray, cap: np.ndarray, cap_angle: np.ndarray, width_px: np.ndarray) -> np.ndarray:
    """Can a primitive's cap meet a tile's cone (with the ramp margin)? numpy twin of
    ``vs_cone_cap_overlap``. ``cones (T, 2, 4)``, ``cap (P, 4)``, ``cap_angle (P,)``, ``width_px (P,)``
    -> ``(T, P)`` bool."""
    ang = cones[:, 0, 3][:, None]
    total = ang + cap_angle[None, :] + cones[:, 1, 0][:, None] * (0.5 * width_px[None, :] + 3.5)
    d = cones[:, 0, :3] @ cap[:, :3].T
    ok = (total >= np.pi) | (d >= np.cos(np.minimum(total, np.pi)) - 1e-6)
    return ok & (ang >= 0)
