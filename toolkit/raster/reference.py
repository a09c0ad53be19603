"""The float64 numpy reference rasterizer (small maps): what the GL path is compared with.

Hidden-surface modes (``hsr``):

- ``"depth"``: a depth test. The nearest fragment whose pixel centre passes every test wins (if none
  does, the nearest fragment with a non-zero mask); coverage is ``min(1, sum of masks)`` so silhouettes
  against the background stay anti-aliased, edges between surfaces are aliased.
- ``"front-to-back"`` [F (19)-(20)]: fragments in front-to-back order of the primitives (a sort by
  distance), ``m_fc = min(m_f, 1 - m_b)``, ``m_b += m_fc``, every attribute ``x_b += m_fc x_f``.
  Because ``m_b`` after k fragments is ``min(1, m_1 + ... + m_k)`` this is one segmented cumulative sum.
- ``"sum"``: masks and attributes summed (watertightness checks; a strip's masks add up to 1).

Colours are premultiplied by coverage (colour over black). Phong-shaded materials are lit per pixel
after the hidden-surface pass from the accumulated normal, base colour and distance.
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError
from toolkit.raster.fragments import CORNER_MODELS, DEFAULT_CORNER_MODEL, evaluate
from toolkit.raster.primitives import FLAG_NORMAL, build_primitives
from toolkit.raster.result import RasterResult
from toolkit.raster.steps import RAMPS, STEPS, delta_texture, map_derivatives
from toolkit.shading.lighting import shade

HSR_MODES = ("depth", "front-to-back", "sum")


def check_options(step: str, hsr: str, ramp: str = "grad", corners: str = DEFAULT_CORNER_MODEL) -> None:
    if step not in STEPS:
        raise InputError(f"step {step!r} (allowed: {', '.join(STEPS)})")
    if hsr not in HSR_MODES:
        raise InputError(f"hsr {hsr!r} (allowed: {', '.join(HSR_MODES)})")
    if ramp not in RAMPS:
        raise InputError(f"ramp {ramp!r} (allowed: {', '.join(RAMPS)})")
    if corners not in CORNER_MODELS:
        raise InputError(f"corners {corners!r} (allowed: {', '.join(CORNER_MODELS)})")


def candidate_pairs(prims, G_valid: np.ndarray, margin_rad: float):
    """(primitive, valid-pixel) pairs whose pixel direction lies in the primitive's cap widened by
    ``margin_rad`` (a KD-tree over the map's directions; the numpy counterpart of tile binning)."""
    from scipy.spatial import cKDTree

    if len(prims) == 0 or len(G_valid) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ang = np.arccos(np.clip(prims.cap[:, 3], -1.0, 1.0)) + margin_rad
    chord = np.where(ang >= np.pi, 2.0 + 1e-9, 2.0 * np.sin(np.minimum(ang, np.pi) / 2.0) + 1e-12)
    tree = cKDTree(G_valid)
    lists = tree.query_ball_point(prims.cap[:, :3], chord)
    counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
    pi = np.repeat(np.arange(len(prims)), counts)
    px = np.fromiter((j for x in lists for j in x), dtype=np.int64, count=int(counts.sum()))
    return pi, px


def rasterize_reference(scene, dirs, valid, eye, *, step: str = "pstep", hsr: str = "depth", ramp: str = "grad",
                        miter: bool = True, delta: np.ndarray | None = None, cull_back="auto",
                        prims=None, corners: str = DEFAULT_CORNER_MODEL) -> RasterResult:
    """Rasterize ``scene`` into a perspective map in float64.

    Parameters
    ----------
    scene : toolkit.raster.scene.Scene
    dirs : (H, W, 3) float64
        Unit directions in the scene's (world) frame.
    valid : (H, W) bool
    eye : (3,) float64
        World position of the centre of projection, metres.
    step : {"bstep", "pstep", "gpstep"}
    hsr : {"depth", "front-to-back", "sum"}
    ramp : {"grad", "fwidth"}
        Ramp width of pstep (and line profiles): gradient length or ``fwidth``.
    corners : {"overlap", "min"}
        How a triangle's edge ramps combine (:func:`toolkit.raster.fragments.overlap_coverage`, or their
        minimum as (1b) prints it).
    miter : bool
        Apply the miter (bounding-cap) test to triangles [F (4)-(6)].
    delta : (H, W) float64, optional
        gpstep's delta texture; default ``delta_texture(dirs, valid, kind="grad")``: eq. (3a) as printed
        (``kind="eq3a"``) depends on how the pixel frame is oriented against x, y, z and errs by about
        0.03 on the edges of a 90 degree rectilinear map (0.018 with ``"grad"``).
    cull_back : {False, True, "auto"}
        Two-sided, every back face culled, or (default) the back faces of the closed parts that the
        eye cannot see (:func:`toolkit.raster.topology.auto_cull`: the surface seen does not change);
        "auto" culls nothing in the sum mode, which adds hidden surfaces too.

    Returns
    -------
    RasterResult
        float64 arrays; ``depth`` is the distance ``r`` in metres (0 where nothing is covered).
    """
    check_options(step, hsr, ramp, corners)
    from toolkit.raster.topology import check_cull, resolve_cull

    check_cull(cull_back)
    cull_back = resolve_cull(cull_back, hsr)
    dirs = np.asarray(dirs, dtype=np.float64)
    valid = np.asarray(valid, dtype=bool)
    H, W = valid.shape
    eye = np.asarray(eye, dtype=np.float64).reshape(3)
    dgx, dgy = map_derivatives(dirs, valid)
    if delta is None:
        delta = delta_texture(dirs, valid, kind="grad")
    if prims is None:
        prims = build_primitives(scene, eye, cull_back=cull_back, by_kind=hsr != "front-to-back")
    vidx = np.flatnonzero(valid.ravel())
    Gf = dirs.reshape(-1, 3)[vidx]
    px_ang = np.sqrt(np.maximum(np.sum(dgx ** 2, -1), np.sum(dgy ** 2, -1))).ravel()[vidx]
    wmax = max(1.0, float(prims.width.max()) if len(prims) else 1.0)
    margin = float(px_ang.max() if len(px_ang) else 0.0) * (0.5 * wmax + 3.5) + 1e-9
    pi, pv = candidate_pairs(prims, Gf, margin)
    pix = vidx[pv]
    fr = evaluate(prims, pi, dirs.reshape(-1, 3)[pix], dgx.reshape(-1, 3)[pix], dgy.reshape(-1, 3)[pix],
                  delta.ravel()[pix], step=step, ramp=ramp, miter=miter, materials=scene.materials,
                  corners=corners)
    keep = fr["mask"] > 0
    pi, pix = pi[keep], pix[keep]
    fr = {k: v[keep] for k, v in fr.items()}
    N = H * W
    cov = np.zeros(N)
    col = np.zeros((N, 3))
    nrm = np.zeros((N, 3))
    dep = np.zeros(N)
    pid = np.full(N, -1, np.int64)
    bary = np.zeros((N, 3))

    if hsr == "depth":
        cov = np.minimum(1.0, np.bincount(pix, weights=fr["mask"], minlength=N))
        order = np.lexsort((pi, fr["r"], ~fr["inside"], pix))
        first = np.ones(len(order), bool)
        first[1:] = pix[order][1:] != pix[order][:-1]
        win = order[first]
        wp = pix[win]
        col[wp] = fr["color"][win] * cov[wp, None]
        nrm[wp] = fr["normal"][win]
        dep[wp] = fr["r"][win]
        pid[wp] = pi[win]
        bary[wp] = fr["bary"][win]
    else:
        order = np.lexsort((pi, pix))  # primitives are already sorted front to back
        ps, ms = pix[order], fr["mask"][order]
        if hsr == "front-to-back":
            cs = np.cumsum(ms)
            start = np.ones(len(ps), bool)
            start[1:] = ps[1:] != ps[:-1]
            seg_first = np.maximum.accumulate(np.where(start, np.arange(len(ps)), 0))
            before = np.where(seg_first > 0, cs[seg_first - 1], 0.0)
            mb = np.minimum(1.0, cs - before)
            prev = np.where(start, 0.0, np.concatenate([[0.0], mb[:-1]]))
            wts = mb - prev
        else:
            wts = ms
        wfull = np.empty_like(wts)
        wfull[order] = wts
        cov = np.bincount(pix, weights=wfull, minlength=N)
        for c in range(3):
            col[:, c] = np.bincount(pix, weights=wfull * fr["color"][:, c], minlength=N)
            nrm[:, c] = np.bincount(pix, weights=wfull * fr["normal"][:, c], minlength=N)
        ok = cov > 0
        dep[ok] = np.bincount(pix, weights=wfull * fr["r"], minlength=N)[ok] / cov[ok]
        o2 = np.lexsort((pi, -wfull, pix))
        first = np.ones(len(o2), bool)
        first[1:] = pix[o2][1:] != pix[o2][:-1]
        win = o2[first]
        pid[pix[win]] = pi[win]
        bary[pix[win]] = fr["bary"][win]
    # deferred per-pixel lighting of Phong materials
    flags = prims.flags[np.maximum(pid, 0)] if len(prims) else np.zeros(N, np.int64)
    lit = (pid >= 0) & ((flags & FLAG_NORMAL) != 0) & (cov > 0)
    if np.any(lit):
        G = dirs.reshape(-1, 3)
        mats = prims.material[pid[lit]]
        li = np.flatnonzero(lit)
        for mi in np.unique(mats):
            s = li[mats == mi]
            base = col[s] / cov[s, None]
            pts = eye + dep[s, None] * G[s]
            col[s] = shade(base, nrm[s], pts, eye, scene.materials[mi], scene.lights, scene.ambient) * cov[s, None]
    return RasterResult(color=col.reshape(H, W, 3), coverage=cov.reshape(H, W), depth=dep.reshape(H, W),
                        prim_id=pid.reshape(H, W), bary=bary.reshape(H, W, 3), prims=prims)
