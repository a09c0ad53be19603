"""Exact ray / spherical-mirror intersection and reflection (FORMULAS.md eq. 32).

Pure numpy. A spherical mirror is the sphere ``|x - c| = r`` seen from outside; its usable (silvered)
part is the cap of points ``c + r u`` with ``angle(u, cap_axis) <= cap_half_angle``. A ray that hits
the sphere outside the cap, grazes it, or starts inside it is masked, never NaN.

Eq. 32 in the mirror's own frame (centre at the origin, radius 1): with the mirror point/normal
``N`` and the projector at ``P``, the incident vector is ``I = N - P`` and the reflected direction
``R = normalize(I - 2 (I.N) N)``. Here the same reflection is written for any centre and radius.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: Rays whose incidence cosine on a surface or mirror is below this are "grazing" and masked.
GRAZE_COS = 1e-3


def _as_rays(origins, dirs):
    o = np.asanyarray(origins, dtype=np.float64)
    d = np.asanyarray(dirs, dtype=np.float64)
    o, d = np.broadcast_arrays(o, d)
    return o.reshape(-1, 3), d.reshape(-1, 3), d.shape[:-1]


def normalize(v: np.ndarray) -> np.ndarray:
    """Unit vectors along the last axis; zero vectors stay zero (never NaN).

    >>> normalize(np.array([3.0, 0.0, 4.0])).tolist()
    [0.6, 0.0, 0.8]
    """
    v = np.asanyarray(v, dtype=np.float64)
    n = np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.sum(a * b, axis=-1)`` of ``(..., 3)`` arrays, to the bit (the same products, summed in its
    order: (x + y) + z), without numpy's slow reduction over a last axis of 3 (a third of the time).

    >>> row_dot(np.array([[1.0, 2.0, 3.0]]), np.array([[4.0, 5.0, 6.0]])).tolist()
    [32.0]
    """
    r = a[..., 0] * b[..., 0]
    r += a[..., 1] * b[..., 1]
    r += a[..., 2] * b[..., 2]
    return r


def row_norm(a: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(a, axis=-1)`` of an ``(..., 3)`` array, to the bit (:func:`row_dot`'s order).

    >>> row_norm(np.array([[3.0, 4.0, 12.0]])).tolist()
    [13.0]
    """
    return np.sqrt(row_dot(a, a))


def reflect(dirs: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Mirror reflection ``d - 2 (d.n) n`` (eq. 32b), renormalized.

    Parameters
    ----------
    dirs : (..., 3) float64
        Incident directions (any length).
    normals : (..., 3) float64
        Unit surface normals.

    >>> reflect(np.array([1.0, -1.0, 0.0]), np.array([0.0, 1.0, 0.0])).round(6).tolist()
    [0.707107, 0.707107, 0.0]
    """
    d = np.asanyarray(dirs, dtype=np.float64)
    n = np.asanyarray(normals, dtype=np.float64)
    return normalize(d - 2.0 * row_dot(d, n)[..., None] * n)


def ray_sphere_roots(origins, dirs, center, radius, *, unit: bool = False):
    """Both ray parameters where ``o + t d`` (``d`` unit) meets the sphere.

    ``unit=True`` promises that ``dirs`` are already unit vectors (skips the normalization).

    Returns
    -------
    t_near, t_far : (n,) float64
        Roots with ``t_near <= t_far``; 0 where there is no real root.
    real : (n,) bool
        True where the line meets the sphere (discriminant > 0).
    """
    o, d, _ = _as_rays(origins, dirs)
    if not unit:
        d = normalize(d)
    oc = o - np.asarray(center, dtype=np.float64)
    b = np.einsum("ij,ij->i", d, oc)
    c = np.einsum("ij,ij->i", oc, oc) - float(radius) ** 2
    disc = b * b - c
    real = disc > 0.0
    sq = np.sqrt(np.where(real, disc, 0.0))
    # numerically stable pair: q = -(b + sign(b) sq); roots q and c/q
    sign = np.where(b >= 0.0, 1.0, -1.0)
    q = -(b + sign * sq)
    safe_q = np.where(q != 0.0, q, 1.0)
    r1 = np.where(q != 0.0, q, 0.0)
    r2 = np.where(q != 0.0, c / safe_q, 0.0)
    t_near = np.where(real, np.minimum(r1, r2), 0.0)
    t_far = np.where(real, np.maximum(r1, r2), 0.0)
    return t_near, t_far, real


def cap_mask(points, center, cap_axis, cap_half_angle_deg: float) -> np.ndarray:
    """True where ``points`` (on the sphere) lie in the usable cap (eq. 32's mirror-bounds mask).

    Parameters
    ----------
    points : (n, 3) float64, metres
    center : (3,) float64
    cap_axis : (3,) float64
        Unit vector from the centre out of the cap (normalized here).
    cap_half_angle_deg : float
        180 makes the whole sphere usable.
    """
    u = normalize(np.asanyarray(points, dtype=np.float64) - np.asarray(center, dtype=np.float64))
    axis = normalize(np.asarray(cap_axis, dtype=np.float64))
    cos_lim = np.cos(np.radians(float(cap_half_angle_deg)))
    if cap_half_angle_deg >= 180.0:
        return np.ones(u.shape[:-1], dtype=bool)
    return np.sum(u * axis, axis=-1) >= cos_lim - 1e-12


class MirrorBounce(NamedTuple):
    """One bounce on a spherical mirror, for ``n`` rays (all arrays masked: 0 where invalid).

    point : (n, 3) mirror point hit, metres
    normal : (n, 3) outward mirror normal at the point
    reflected : (n, 3) unit reflected direction (eq. 32b)
    t : (n,) distance from the ray origin to the mirror point, metres
    hit : (n,) the ray meets the sphere from outside, in front of its origin, not grazing
    in_cap : (n,) ``hit`` and the point is in the usable cap (the reflection is valid)
    grazing : (n,) the ray meets the sphere with incidence cosine below :data:`GRAZE_COS`
    """

    point: np.ndarray
    normal: np.ndarray
    reflected: np.ndarray
    t: np.ndarray
    hit: np.ndarray
    in_cap: np.ndarray
    grazing: np.ndarray


def sphere_mirror_bounce(origins, dirs, center, radius_m: float, cap_axis=(0.0, 0.0, 1.0),
                         cap_half_angle_deg: float = 180.0, t_min: float = 1e-9) -> MirrorBounce:
    """Intersect rays with a convex spherical mirror and reflect them (eq. 32a-b).

    Parameters
    ----------
    origins, dirs : (n, 3) float64
        Ray origins (metres) and directions (normalized here).
    center : (3,) float64, metres
    radius_m : float
    cap_axis, cap_half_angle_deg
        The usable cap, see :func:`cap_mask`.
    t_min : float
        Hits closer than this to the origin are ignored (self-intersection guard).

    Returns
    -------
    MirrorBounce
        Rays that start inside the sphere, miss it, hit it behind their origin or graze it have
        ``hit = False``; rays that hit outside the cap have ``hit = True, in_cap = False``.
    """
    o, d, _ = _as_rays(origins, dirs)
    d = normalize(d)
    c = np.asarray(center, dtype=np.float64)
    t_near, _t_far, real = ray_sphere_roots(o, d, c, radius_m)
    outside = np.sum((o - c) ** 2, axis=-1) > float(radius_m) ** 2
    front = real & outside & (t_near > t_min)
    t = np.where(front, t_near, 0.0)
    p = o + t[:, None] * d
    n = normalize(p - c)
    cos_inc = -row_dot(d, n)
    grazing = front & (cos_inc < GRAZE_COS)
    hit = front & ~grazing
    in_cap = hit & cap_mask(p, c, cap_axis, cap_half_angle_deg)
    r = reflect(d, n)
    z3 = np.zeros_like(p)
    return MirrorBounce(
        point=np.where(hit[:, None], p, z3),
        normal=np.where(hit[:, None], n, z3),
        reflected=np.where(in_cap[:, None], r, z3),
        t=np.where(hit, t, 0.0),
        hit=hit,
        in_cap=in_cap,
        grazing=grazing,
    )
