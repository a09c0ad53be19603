"""Quality of every projector pixel: how dense and how stretched it lands, seen from the surface and the eye.

From the bake's world-position pass ``S(u, v)`` (metres, per pixel) the footprint Jacobian
``J = [dS/du, dS/dv]`` (3 x 2, metres per pixel; one-sided differences across depth jumps, as the
blend's :class:`toolkit.maps.blend.CoverageLocator` computes them) gives, per pixel:

- ``px_per_m = 1 / sqrt(|dS/du x dS/dv|)``: pixels per metre on the surface (geometric mean of the
  two directions);
- ``stretch = sigma_1 / sigma_2`` (>= 1): the ratio of J's singular values, how elongated the
  pixel's footprint is (1 = square pixels land square);
- ``px_per_deg``: the same footprint seen from the eye O: ``a = (I - r r^T) dS / |S - O|`` (radians
  per pixel, ``r`` the unit ray from the eye), ``px_per_deg = (pi / 180) / sqrt(|a_u x a_v|)``,
  against :data:`ACUITY_PX_PER_DEG` (1 arcminute). Computed as ``|a_u x a_v| =
  |det(dS/du, dS/dv, S - O)| / |S - O|^3``: both projections lie in the plane normal to ``r``, so
  their cross product is ``r`` times its component along ``r``, and removing multiples of ``r`` from
  two columns of a determinant does not change it (no projection, no cancellation);
- ``incidence_deg``: the angle between the arriving light (from the mirror point, or the projector)
  and the surface normal.

A bake at a reduced resolution (``scale`` < 1) stands for the full one: densities are divided by
``scale`` (exact to first order: the footprint is a local derivative), stretch and incidence are
unchanged. Pure numpy.
"""

from __future__ import annotations

import numpy as np

from toolkit.raster.vec import _ccross, _planes, _dot, _length

ACUITY_PX_PER_DEG = 60.0  # 1 arcminute visual acuity


def footprint_figures(du: np.ndarray, dv: np.ndarray):
    """``(px_per_m, stretch, ok)`` from footprint vectors ``du, dv (..., 3)`` in metres per pixel.

    >>> pm, st, ok = footprint_figures(np.array([[0.01, 0, 0]]), np.array([[0, 0.02, 0]]))
    >>> round(float(pm[0]), 4), round(float(st[0]), 4)
    (70.7107, 2.0)
    """
    u, v = _planes(du), _planes(dv)
    a, b, c = _dot(u, u), _dot(u, v), _dot(v, v)
    area = _length(_ccross(u, v))
    ok = area > 1e-18
    half_tr = 0.5 * (a + c)
    disc = np.sqrt(np.maximum(0.25 * (a - c) ** 2 + b * b, 0.0))
    l1 = half_tr + disc
    l2 = np.maximum(half_tr - disc, 0.0)
    ok &= l2 > 0
    px_per_m = np.where(ok, 1.0 / np.sqrt(np.where(ok, area, 1.0)), 0.0)
    stretch = np.where(ok, np.sqrt(np.where(ok, l1, 1.0) / np.where(ok, l2, 1.0)), 0.0)
    return px_per_m, stretch, ok


def angular_density(points, du, dv, eye):
    """``(px_per_deg, ok)``: pixels per degree of a footprint ``du, dv`` at ``points`` seen from ``eye``.

    The seen area ``|a_u x a_v| = |det(du, dv, S - O)| / |S - O|^3`` (see the module's docstring).

    >>> pd, ok = angular_density(np.array([[0.0, 0, 2]]), np.array([[0.01, 0, 0]]), np.array([[0, 0.01, 0]]),
    ...                          np.zeros(3))
    >>> round(float(pd[0]), 4)  # 0.005 rad a pixel each way: (pi / 180) / 0.005
    3.4907
    """
    e = np.asarray(eye, dtype=np.float64).reshape(3)
    p = _planes(points)
    rel = (p[0] - e[0], p[1] - e[1], p[2] - e[2])
    dist = _length(rel)
    ok = dist > 1e-9
    d = np.where(ok, dist, 1.0)
    area = np.abs(_dot(_ccross(_planes(du), _planes(dv)), rel)) / (d * d * d)
    ok &= area > 1e-24
    return np.where(ok, (np.pi / 180.0) / np.sqrt(np.where(ok, area, 1.0)), 0.0), ok


def incidence_deg(bake) -> np.ndarray:
    """Angle (degrees) between the light arriving at each lit pixel's surface point and the normal; 0 unlit."""
    src = np.broadcast_to(np.asarray(bake.projector_position, dtype=np.float64), bake.world_position.shape)
    if bake.mirror_point is not None and bake.mirror_ok is not None:
        src = np.where(bake.mirror_ok[..., None], bake.mirror_point, src)
    d = bake.world_position - src
    n = np.linalg.norm(d, axis=-1)
    cos = -np.sum(d * bake.surface_normal, -1) / np.where(n > 0, n, 1.0)
    ang = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return np.where(bake.hit, ang, 0.0)


def pixel_quality(bake, locator, eye, *, seen=None, scale: float = 1.0) -> dict:
    """Per-pixel quality maps of one projector, each ``(H, W) float64`` (0 where not defined).

    Parameters
    ----------
    bake : toolkit.bake.passes.ProjectorBake
    locator : toolkit.maps.blend.CoverageLocator of that bake (holds the footprint Jacobian)
    eye : (3,) metres
    seen : (H, W) bool, optional -- pixels the viewer sees (the viewer map's valid); px/deg only there
    scale : float -- the bake's resolution / the projector's real one

    Returns
    -------
    dict with ``px_per_m``, ``stretch``, ``px_per_deg``, ``incidence_deg``, ``valid`` (footprint
    known), ``seen`` (px/deg known).
    """
    from toolkit.projection.maps import PARALLEL_ITEMS, run_together

    du, dv = locator.du, locator.dv
    # three independent per-pixel passes: on threads for a large picture
    (pm, st, ok), (pd, okd), inc = run_together(
        lambda: footprint_figures(du, dv), lambda: angular_density(bake.world_position, du, dv, eye),
        lambda: incidence_deg(bake), threads=None if bake.hit.size >= PARALLEL_ITEMS else 1)
    ok &= bake.hit
    okd &= ok & (seen if seen is not None else True)
    return {
        "px_per_m": np.where(ok, pm / scale, 0.0),
        "stretch": np.where(ok, st, 0.0),
        "px_per_deg": np.where(okd, pd / scale, 0.0),
        "incidence_deg": inc,
        "valid": ok,
        "seen": okd,
    }


def summarize(values: np.ndarray, mask: np.ndarray) -> dict:
    """``min``, ``median``, ``p95``, ``max`` of ``values[mask]`` (None when empty)."""
    x = np.asarray(values)[np.asarray(mask, dtype=bool)]
    if x.size == 0:
        return {"min": None, "median": None, "p95": None, "max": None}
    return {"min": float(x.min()), "median": float(np.median(x)), "p95": float(np.percentile(x, 95)),
            "max": float(x.max())}


def uniformity(values: np.ndarray, mask: np.ndarray) -> float | None:
    """Brightness uniformity ``min / max`` over ``mask`` (1 = perfectly even; None when nothing is lit)."""
    x = np.asarray(values)[np.asarray(mask, dtype=bool)]
    if x.size == 0 or x.max() <= 0:
        return None
    return float(x.min() / x.max())


def robust_uniformity(values: np.ndarray, mask: np.ndarray) -> float | None:
    """``p1 / p99`` over ``mask``: the uniformity without the 1% extremes (grazing pillar sides, edges)."""
    x = np.asarray(values)[np.asarray(mask, dtype=bool)]
    if x.size == 0 or np.percentile(x, 99) <= 0:
        return None
    return float(np.percentile(x, 1) / np.percentile(x, 99))
