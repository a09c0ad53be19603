"""Projections of [S] §3.1: sphere "fish-eye" lens, ellipsoid wide-angle lens, oblique plane.

All work on AOV-scaled view coordinates ``f`` (see :mod:`toolkit.projection.base`); directions are
in the OpenCV camera frame. Pure numpy.
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError
from toolkit.projection.base import AOV_TYPES, ViewModel, finite_rows

__all__ = ["SphereFisheye", "EllipsoidLens", "ObliquePlane", "rotation_ypr"]


def _check_fov_type(name, fov_type):
    if fov_type not in AOV_TYPES:
        raise InputError(f"{name}: fov_type={fov_type!r} unknown (allowed: {', '.join(AOV_TYPES)})")


class SphereFisheye(ViewModel):
    """Sphere "fish-eye" lens [S] §3.1.2: ``x' = r x / |P|, y' = r y / |P|`` (front hemisphere).

    The picture edge along the AOV axis is at ``fov/2`` from the axis, so ``f = (x, y) / sin(fov/2)``
    for a unit direction: the same law as the orthographic universal model (k = -1).
    """

    name = "spherelens"
    PARAMS = {"fov": ("float", 180.0, "angle of view, degrees, (0, 180]"),
              "fov_type": ("choice", "horizontal", AOV_TYPES)}

    def __init__(self, fov=180.0, fov_type="horizontal"):
        fov = float(fov)
        if not 0.0 < fov <= 180.0:
            raise InputError(f"spherelens: fov={fov} must be in (0, 180]")
        _check_fov_type(self.name, fov_type)
        super().__init__(fov=fov, fov_type=fov_type)
        self.c = np.sin(np.radians(fov) / 2)

    def _unproject_f(self, f):
        u = f * self.c
        q = 1.0 - np.sum(u * u, axis=-1)
        ok = q >= -1e-14  # the rim, up to rounding
        return np.concatenate([u, np.sqrt(np.maximum(q, 0.0))[..., None]], axis=-1), ok

    def _project_f(self, v):
        return v[..., :2] / self.c, v[..., 2] >= 0


class EllipsoidLens(ViewModel):
    """Ellipsoid wide-angle lens [S] §3.1.3, ``a^2 x^2 + b^2 y^2 + z^2 = R^2``.

    ``x' = R a x / N, y' = R b y / N`` with ``N = sqrt(a^2 x^2 + b^2 y^2 + z^2)`` (front hemisphere).
    The picture is scaled so that the AOV edge ``f_x = 1`` looks ``fov/2`` to the side in the
    horizontal plane: ``f = (x', y') / (R c)``, ``c = a sin(h) / sqrt(a^2 sin^2 h + cos^2 h)``. The
    formulas use ``c / a`` directly, so they stay finite and accurate for ``a, b -> 0``.
    """

    name = "ellipsoid"
    PARAMS = {"a": ("float", 1.0, "x semi-axis factor, > 0"), "b": ("float", 1.0, "y semi-axis factor, > 0"),
              "fov": ("float", 180.0, "horizontal angle at the AOV edge, degrees, (0, 180]"),
              "fov_type": ("choice", "horizontal", AOV_TYPES)}

    def __init__(self, a=1.0, b=1.0, fov=180.0, fov_type="horizontal"):
        a, b, fov = float(a), float(b), float(fov)
        if not (a > 0 and b > 0):
            raise InputError(f"ellipsoid: a={a}, b={b} must be > 0")
        if not 0.0 < fov <= 180.0:
            raise InputError(f"ellipsoid: fov={fov} must be in (0, 180]")
        _check_fov_type(self.name, fov_type)
        super().__init__(a=a, b=b, fov=fov, fov_type=fov_type)
        h = np.radians(fov) / 2
        sh, ch = np.sin(h), np.cos(h)
        self.a, self.b = a, b
        self.c_over_a = sh / np.sqrt((a * sh) ** 2 + ch * ch)
        self.c = a * self.c_over_a
        self.b_over_a = b / a

    def _unproject_f(self, f):
        ux, uy = f[..., 0] * self.c, f[..., 1] * self.c
        q = 1.0 - ux * ux - uy * uy
        ok = q >= -1e-14  # the rim, up to rounding
        uz = np.sqrt(np.maximum(q, 0.0))
        # (ux / a, uy / b, uz) with ux / a = fx c/a and uy / b = fy (c/a) / (b/a)
        return np.stack([f[..., 0] * self.c_over_a, f[..., 1] * self.c_over_a / self.b_over_a, uz], axis=-1), ok

    def _project_f(self, v):
        x, y, z = v[..., 0], v[..., 1], v[..., 2]
        n = np.sqrt((self.a * x) ** 2 + (self.b * y) ** 2 + z * z)
        ok = (z >= 0) & (n > 0)
        n = np.where(ok, n, 1.0)
        fx = x / (n * self.c_over_a)
        fy = self.b_over_a * y / (n * self.c_over_a)
        return np.stack([fx, fy], axis=-1), ok


def rotation_ypr(yaw_deg, pitch_deg, roll_deg) -> np.ndarray:
    """``R = R_roll R_pitch R_yaw`` ([S] §3.1.1: yaw first), OpenCV frame: yaw about +Y (turns +Z
    toward +X), pitch about +X (turns +Z toward -Y, i.e. up), roll about +Z. ``(3, 3)`` float64."""
    y, p, r = np.radians([yaw_deg, pitch_deg, roll_deg])
    ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    rp = np.array([[1, 0, 0], [0, np.cos(p), np.sin(p)], [0, -np.sin(p), np.cos(p)]])
    rr = np.array([[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1]])
    return rr @ rp @ ry


class ObliquePlane(ViewModel):
    """Projection on an arbitrary oblique plane [S] §3.1.1.

    The plane passes through ``D = d k`` with orthonormal basis ``(l, m, n) = R (i, j, k)``,
    ``R = R_roll R_pitch R_yaw``. Direction -> plane::

        λ = d (n.k) / (n.P),  x' = λ (l.P) - d (l.k),  y' = λ (m.P) - d (m.k)

    (the thesis prints ``- d c13`` in the ``y'`` line; ``- d c23`` = ``- d (m.k)`` is right). The picture
    spans ``x' = f_x d tan(fov/2)`` (likewise ``y'``). Rays parallel to the plane (``n.P -> 0``) and
    rays that meet it behind the eye are invalid.
    """

    name = "oblique"
    PARAMS = {"yaw": ("float", 0.0, "degrees"), "pitch": ("float", 0.0, "degrees"), "roll": ("float", 0.0, "degrees"),
              "d": ("float", 1.0, "distance of the plane point D along +Z, > 0"),
              "fov": ("float", 90.0, "picture half-extent = d tan(fov/2) along the AOV axis, degrees, (0, 180)"),
              "fov_type": ("choice", "horizontal", AOV_TYPES)}

    def __init__(self, yaw=0.0, pitch=0.0, roll=0.0, d=1.0, fov=90.0, fov_type="horizontal"):
        yaw, pitch, roll, d, fov = (float(x) for x in (yaw, pitch, roll, d, fov))
        if not d > 0:
            raise InputError(f"oblique: d={d} must be > 0")
        if not 0.0 < fov < 180.0:
            raise InputError(f"oblique: fov={fov} must be in (0, 180)")
        _check_fov_type(self.name, fov_type)
        rot = rotation_ypr(yaw, pitch, roll)
        self.l_, self.m_, self.n_ = rot[:, 0], rot[:, 1], rot[:, 2]
        if abs(self.n_[2]) < 1e-9:
            raise InputError(f"oblique: yaw={yaw}, pitch={pitch} put the plane through the eye (n.k = 0); "
                             "|n.k| must exceed 1e-9")
        super().__init__(yaw=yaw, pitch=pitch, roll=roll, d=d, fov=fov, fov_type=fov_type)
        self.d = d
        self.ext = d * np.tan(np.radians(fov) / 2)
        self.nk = self.n_[2]

    def _unproject_f(self, f):
        xp, yp = f[..., 0] * self.ext, f[..., 1] * self.ext
        p = (self.d * np.array([0.0, 0.0, 1.0]) + xp[..., None] * self.l_ + yp[..., None] * self.m_)
        return p, np.ones(f.shape[:-1], dtype=bool)

    def _project_f(self, v):
        npd = v @ self.n_
        ok = npd * np.sign(self.nk) > 1e-12
        lam = self.d * self.nk / np.where(ok, npd, 1.0)
        xp = lam * (v @ self.l_) - self.d * self.l_[2]
        yp = lam * (v @ self.m_) - self.d * self.m_[2]
        f = np.stack([xp, yp], axis=-1) / self.ext
        return f, ok & finite_rows(f)
