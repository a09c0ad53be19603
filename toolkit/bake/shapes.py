"""Exact ray intersection with the venue's analytic surfaces (pure numpy).

Every shape answers ``intersect(origins, dirs) -> ShapeHit`` for ``(n, 3)`` float64 origins and
*unit* directions (the tracer normalizes them once): the nearest hit in front of the ray
origin that lies on the shape's bounded part, the *lit-side* normal there (the side that faces the
audience), and a hit mask. Whether the ray arrives on the lit side or from behind is decided by the
tracer from the sign of ``dirs . normal``.

Shapes: :class:`Dome` (a truncated sphere seen from inside), :class:`Sphere`, :class:`Cylinder`
(an arc of a vertical cylinder), :class:`Rect` (a bounded plane), :class:`Box` (six rectangles) and
:class:`SphereMirror` (a convex mirror with a usable cap). Angles are degrees in the constructors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from toolkit.bake.mirror import cap_mask, normalize, ray_sphere_roots

T_MIN = 1e-7  # metres: hits closer than this to the origin are self-intersections


class ShapeHit(NamedTuple):
    """Nearest hits of ``n`` rays on one shape.

    t : (n,) float64 distance along the unit ray, metres (inf where no hit)
    normal : (n, 3) float64 lit-side unit normal at the hit (0 where no hit)
    hit : (n,) bool
    """

    t: np.ndarray
    normal: np.ndarray
    hit: np.ndarray


def _miss(n: int) -> ShapeHit:
    return ShapeHit(np.full(n, np.inf), np.zeros((n, 3)), np.zeros(n, dtype=bool))


def _pick_root(t_near, t_far, ok_near, ok_far):
    """Nearest of two candidate roots that passes its test; inf where neither does."""
    t = np.where(ok_near, t_near, np.where(ok_far, t_far, np.inf))
    return t, np.isfinite(t)


def _rot_x(deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@dataclass
class Sphere:
    """Whole sphere; ``inside=True`` lights its inner face (normal towards the centre)."""

    center: np.ndarray
    radius_m: float
    inside: bool = True
    name: str = "sphere"

    def _bounded(self, points: np.ndarray) -> np.ndarray:
        return np.ones(points.shape[0], dtype=bool)

    def _lit_normal(self, u: np.ndarray) -> np.ndarray:
        return -u if self.inside else u

    def intersect(self, origins: np.ndarray, dirs: np.ndarray) -> ShapeHit:
        c = np.asarray(self.center, dtype=np.float64)
        t0, t1, real = ray_sphere_roots(origins, dirs, c, self.radius_m, unit=True)
        p0 = origins + t0[:, None] * dirs
        p1 = origins + t1[:, None] * dirs
        ok0 = real & (t0 > T_MIN) & self._bounded(p0)
        ok1 = real & (t1 > T_MIN) & self._bounded(p1)
        t, hit = _pick_root(t0, t1, ok0, ok1)
        p = origins + np.where(hit, t, 0.0)[:, None] * dirs
        n = self._lit_normal((p - c) / self.radius_m)
        return ShapeHit(t, np.where(hit[:, None], n, 0.0), hit)


@dataclass
class Dome(Sphere):
    """A dome: the part of a sphere between two elevations about its (tilted) axis, lit inside.

    ``tilt_deg`` turns the axis (+Z) about world +X; ``elevation_deg = (lo, hi)`` is measured from
    the spring line (0 = horizon ring, 90 = zenith).
    """

    tilt_deg: float = 0.0
    elevation_deg: tuple[float, float] = (0.0, 90.0)
    name: str = "dome"
    axis: np.ndarray = field(init=False)

    def __post_init__(self):
        self.inside = True
        self.axis = _rot_x(self.tilt_deg) @ np.array([0.0, 0.0, 1.0])

    def _bounded(self, points: np.ndarray) -> np.ndarray:
        # points lie on the sphere: (p - c) . axis / r is the sine of the elevation
        sin_e = ((points - np.asarray(self.center, dtype=np.float64)) @ self.axis) / self.radius_m
        lo, hi = np.sin(np.radians(self.elevation_deg[0])), np.sin(np.radians(self.elevation_deg[1]))
        return (sin_e >= lo - 1e-12) & (sin_e <= hi + 1e-12)


@dataclass
class Cylinder:
    """Arc of a vertical cylinder: base-circle centre, radius, height, azimuth range.

    Azimuth 0 is world +Y, counter-clockwise about +Z (towards -X); ``arc_deg = (a0, a1)``.
    """

    center: np.ndarray
    radius_m: float
    height_m: float
    arc_deg: tuple[float, float] = (-180.0, 180.0)
    inside: bool = True
    name: str = "cylinder"

    def _bounded(self, points: np.ndarray) -> np.ndarray:
        rel = points - np.asarray(self.center, dtype=np.float64)
        z_ok = (rel[:, 2] >= -1e-12) & (rel[:, 2] <= self.height_m + 1e-12)
        a0, a1 = self.arc_deg
        span = a1 - a0
        if span >= 360.0:
            return z_ok
        az = np.degrees(np.arctan2(-rel[:, 0], rel[:, 1]))
        return z_ok & (np.mod(az - a0, 360.0) <= span + 1e-9)

    def intersect(self, origins: np.ndarray, dirs: np.ndarray) -> ShapeHit:
        c = np.asarray(self.center, dtype=np.float64)
        n = origins.shape[0]
        o2 = (origins - c)[:, :2]
        d2 = dirs[:, :2]
        a = np.sum(d2 * d2, axis=-1)
        b = np.sum(o2 * d2, axis=-1)
        cc = np.sum(o2 * o2, axis=-1) - self.radius_m ** 2
        disc = b * b - a * cc
        real = (a > 1e-18) & (disc > 0.0)
        if not real.any():
            return _miss(n)
        sq = np.sqrt(np.where(real, disc, 0.0))
        sa = np.where(real, a, 1.0)
        t0 = (-b - sq) / sa
        t1 = (-b + sq) / sa
        p0 = origins + t0[:, None] * dirs
        p1 = origins + t1[:, None] * dirs
        ok0 = real & (t0 > T_MIN) & self._bounded(p0)
        ok1 = real & (t1 > T_MIN) & self._bounded(p1)
        t, hit = _pick_root(t0, t1, ok0, ok1)
        p = origins + np.where(hit, t, 0.0)[:, None] * dirs
        radial = p - c
        radial[:, 2] = 0.0
        u = normalize(radial)
        nrm = -u if self.inside else u
        return ShapeHit(t, np.where(hit[:, None], nrm, 0.0), hit)


@dataclass
class Rect:
    """A bounded plane: centre, lit-side normal, up vector, size ``(width, height)`` in metres."""

    center: np.ndarray
    normal: np.ndarray
    up: np.ndarray
    size_m: tuple[float, float]
    name: str = "plane"

    def __post_init__(self):
        n = normalize(np.asarray(self.normal, dtype=np.float64))
        up = np.asarray(self.up, dtype=np.float64)
        up = normalize(up - (up @ n) * n)
        if not np.any(up):
            raise ValueError(f"plane {self.name!r}: 'up' is parallel to 'normal'")
        self.normal, self.up = n, up
        self.right = np.cross(up, n)  # seen from the lit side, looking along -normal

    def intersect(self, origins: np.ndarray, dirs: np.ndarray) -> ShapeHit:
        c = np.asarray(self.center, dtype=np.float64)
        denom = dirs @ self.normal
        ok = np.abs(denom) > 1e-15
        t = np.where(ok, ((c - origins) @ self.normal) / np.where(ok, denom, 1.0), np.inf)
        p = origins + np.where(np.isfinite(t), t, 0.0)[:, None] * dirs
        rel = p - c
        w, h = self.size_m
        inside = (np.abs(rel @ self.right) <= w / 2 + 1e-12) & (np.abs(rel @ self.up) <= h / 2 + 1e-12)
        hit = ok & (t > T_MIN) & inside
        t = np.where(hit, t, np.inf)
        return ShapeHit(t, np.where(hit[:, None], self.normal, 0.0), hit)


@dataclass
class Box:
    """An axis-aligned box made of six :class:`Rect` faces (lit inside when ``inside``)."""

    center: np.ndarray
    size_m: tuple[float, float, float]
    inside: bool = True
    name: str = "box"

    def __post_init__(self):
        c = np.asarray(self.center, dtype=np.float64)
        sx, sy, sz = self.size_m
        half = np.array([sx, sy, sz]) / 2
        faces = []
        ez = np.array([0.0, 0.0, 1.0])
        ey = np.array([0.0, 1.0, 0.0])
        for axis in range(3):
            for sign in (-1.0, 1.0):
                out = np.zeros(3)
                out[axis] = sign
                up = ez if axis != 2 else ey
                # width along right = up x normal, height along up
                nrm = -out if self.inside else out
                right = np.cross(up, nrm)
                w = abs(right @ np.array([sx, sy, sz]))
                h = abs(up @ np.array([sx, sy, sz]))
                faces.append(Rect(c + out * half[axis], nrm, up, (w, h), name=self.name))
        self.faces = faces

    def intersect(self, origins: np.ndarray, dirs: np.ndarray) -> ShapeHit:
        best = _miss(origins.shape[0])
        t, nrm, hit = best.t.copy(), best.normal.copy(), best.hit.copy()
        for face in self.faces:
            fh = face.intersect(origins, dirs)
            closer = fh.hit & (fh.t < t)
            t = np.where(closer, fh.t, t)
            nrm = np.where(closer[:, None], fh.normal, nrm)
            hit |= closer
        return ShapeHit(t, nrm, hit)


@dataclass
class SphereMirror:
    """Convex spherical mirror hit from outside; ``usable(points)`` is the cap mask (eq. 32)."""

    center: np.ndarray
    radius_m: float
    cap_axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    cap_half_angle_deg: float = 180.0
    name: str = "mirror"

    def intersect(self, origins: np.ndarray, dirs: np.ndarray) -> ShapeHit:
        c = np.asarray(self.center, dtype=np.float64)
        t0, _t1, real = ray_sphere_roots(origins, dirs, c, self.radius_m, unit=True)
        outside = np.sum((origins - c) ** 2, axis=-1) > self.radius_m ** 2
        hit = real & outside & (t0 > T_MIN)
        t = np.where(hit, t0, np.inf)
        p = origins + np.where(hit, t0, 0.0)[:, None] * dirs
        n = normalize(p - c)
        return ShapeHit(t, np.where(hit[:, None], n, 0.0), hit)

    def usable(self, points: np.ndarray, shading_normals=None) -> np.ndarray:
        return cap_mask(points, self.center, self.cap_axis, self.cap_half_angle_deg)

    def origin_inside(self, origin: np.ndarray) -> bool:
        return float(np.sum((np.asarray(origin, float) - np.asarray(self.center, float)) ** 2)) <= self.radius_m ** 2
