"""Multi-screen layouts: n-screen array (36) and VR side-by-side with IPD and lens distortion (37).

Directions are in the OpenCV camera frame (+X right, +Y down, +Z forward). Pure numpy.
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError
from toolkit.projection.base import PerspectiveModel, _inside, _size, as_points, finite_rows, normalize

__all__ = ["NScreen", "VRSideBySide"]


class NScreen(PerspectiveModel):
    """``n`` flat screens side by side ([F] eq. (36)), each a rectilinear view of horizontal angle Ω_h.

    Screen ``i = floor(n s)`` is turned by ``(i + (1 - n)/2) Ω_h`` about the vertical axis (to the right
    for positive angles), so the screens meet edge to edge around the viewer.
    """

    name = "nscreen"
    PARAMS = {
        "n": ("int", 3, "number of screens, >= 1"),
        "fov": ("float", 60.0, "horizontal angle of view of each screen, degrees, (0, 180)"),
    }

    def __init__(self, n=3, fov=60.0):
        n, fov = int(n), float(fov)
        if n < 1:
            raise InputError(f"nscreen: n={n} must be >= 1")
        if not 0.0 < fov < 180.0:
            raise InputError(f"nscreen: fov={fov} must be in (0, 180)")
        super().__init__(n=n, fov=fov)
        self.n = n
        self.omega = np.radians(fov)
        self.tan_h = np.tan(self.omega / 2)

    def _yaw(self, i):
        return (i + (1.0 - self.n) / 2.0) * self.omega

    def unproject(self, st, size):
        st = as_points(st, 2, "st")
        w, h = _size(size)
        ok = finite_rows(st)
        st = np.where(ok[..., None], st, 0.0)
        x = self.n * st[..., 0]
        i = np.clip(np.floor(x), 0, self.n - 1)
        a_sub = w / (self.n * h)
        fx = (2.0 * (x - i) - 1.0) * self.tan_h
        fy = (2.0 * st[..., 1] - 1.0) / a_sub * self.tan_h
        yaw = self._yaw(i)
        c, s = np.cos(yaw), np.sin(yaw)
        v = np.stack([fx * c + s, fy, -fx * s + c], axis=-1)
        return normalize(v, ok)

    def project(self, dirs, size):
        v = as_points(dirs, 3, "dirs")
        v, ok = normalize(np.where(finite_rows(v)[..., None], v, 0.0))
        w, h = _size(size)
        a_sub = w / (self.n * h)
        st = np.zeros(v.shape[:-1] + (2,))
        found = np.zeros(v.shape[:-1], dtype=bool)
        for i in range(self.n):
            yaw = self._yaw(i)
            c, s = np.cos(yaw), np.sin(yaw)
            lx = v[..., 0] * c - v[..., 2] * s
            lz = v[..., 0] * s + v[..., 2] * c
            front = lz > 1e-300
            lzs = np.where(front, lz, 1.0)
            sl = 0.5 * (lx / lzs / self.tan_h + 1.0)
            tl = 0.5 * (v[..., 1] / lzs / self.tan_h * a_sub + 1.0)
            here = ok & front & ~found & (sl >= -1e-12) & (sl <= 1 + 1e-12) & (tl >= -1e-12) & (tl <= 1 + 1e-12)
            st[..., 0] = np.where(here, (i + np.clip(sl, 0, 1)) / self.n, st[..., 0])
            st[..., 1] = np.where(here, tl, st[..., 1])
            found |= here
        return _inside(st, ok & found)


class VRSideBySide(PerspectiveModel):
    """VR side by side ([F] eq. (37)): left eye in ``s < 1/2``, right eye in ``s >= 1/2``.

    Each eye's lens centre sits ``ipd/2`` of the screen width either side of the screen centre. With
    ``f'`` the position relative to the lens centre in units of half the screen height::

        f'' = f' (1 + k1 |f'|^2 + k2 |f'|^4) / (1 + k1 + k2)
        v   = normalize(f''_x, f''_y, cot(Ω_v / 2))

    Directions are in each eye's own frame. :meth:`project` maps into the half of ``eye``
    (``left`` by default): every direction appears once per eye.
    """

    name = "vr"
    PARAMS = {
        "fov": ("float", 90.0, "vertical angle of view per eye, degrees, (0, 180)"),
        "ipd": ("float", 0.5, "distance between the lens centres, fraction of the screen width"),
        "k1": ("float", 0.0, "radial distortion, |f'|^2 term"),
        "k2": ("float", 0.0, "radial distortion, |f'|^4 term"),
        "eye": ("choice", "left", ("left", "right")),
    }

    def __init__(self, fov=90.0, ipd=0.5, k1=0.0, k2=0.0, eye="left"):
        fov, ipd, k1, k2 = float(fov), float(ipd), float(k1), float(k2)
        if not 0.0 < fov < 180.0:
            raise InputError(f"vr: fov={fov} must be in (0, 180)")
        if not 0.0 <= ipd <= 1.0:
            raise InputError(f"vr: ipd={ipd} must be in [0, 1] (fraction of the screen width)")
        if abs(1.0 + k1 + k2) < 1e-9:
            raise InputError(f"vr: 1 + k1 + k2 = 0 (k1={k1}, k2={k2}) cannot be normalized")
        if eye not in ("left", "right"):
            raise InputError(f"vr: eye={eye!r} unknown (allowed: left, right)")
        super().__init__(fov=fov, ipd=ipd, k1=k1, k2=k2, eye=eye)
        self.cot = 1.0 / np.tan(np.radians(fov) / 2)
        self.k1, self.k2 = k1, k2
        self.norm = 1.0 + k1 + k2
        # the radial law is invertible up to its first fold
        rr = np.linspace(0, 20, 20001)
        d = (1 + 3 * k1 * rr**2 + 5 * k2 * rr**4) / self.norm
        bad = np.nonzero(d <= 0)[0]
        self.r_max = rr[bad[0] - 1] if bad.size else np.inf
        self.rd_max = self._law(self.r_max) if bad.size else np.inf

    def _law(self, r):
        r2 = r * r
        return r * (1 + self.k1 * r2 + self.k2 * r2 * r2) / self.norm

    def _centre(self, right, size):
        return 0.5 + np.where(right, 0.5, -0.5) * self.params["ipd"]

    def unproject(self, st, size):
        st = as_points(st, 2, "st")
        w, h = _size(size)
        ok = finite_rows(st)
        st = np.where(ok[..., None], st, 0.0)
        right = st[..., 0] >= 0.5
        fx = (st[..., 0] - self._centre(right, size)) * 2.0 * w / h
        fy = 2.0 * st[..., 1] - 1.0
        r = np.hypot(fx, fy)
        ok &= r <= self.r_max
        g = np.where(r > 0, self._law(r) / np.where(r > 0, r, 1.0), 1.0 / self.norm)
        v = np.stack([fx * g, fy * g, np.full_like(fx, self.cot)], axis=-1)
        return normalize(v, ok)

    def project(self, dirs, size):
        v = as_points(dirs, 3, "dirs")
        v, ok = normalize(np.where(finite_rows(v)[..., None], v, 0.0))
        w, h = _size(size)
        ok &= v[..., 2] > 1e-300
        z = np.where(ok, v[..., 2], 1.0)
        gx, gy = v[..., 0] / z * self.cot, v[..., 1] / z * self.cot
        rd = np.hypot(gx, gy)
        ok &= rd <= self.rd_max
        rdc = np.where(ok, np.minimum(rd, self.rd_max), 0.0)
        # safeguarded Newton on the radial law, monotone on [0, r_max]: keep a bracket [lo, hi]
        lo = np.zeros_like(rdc)
        hi = np.full_like(rdc, min(self.r_max, 1e6))
        for _ in range(60):  # grow hi until it brackets (only needed without a fold)
            short = self._law(hi) < rdc
            if not short.any() or np.isfinite(self.r_max):
                break
            hi = np.where(short, 2.0 * hi, hi)
        r = np.minimum(rdc, hi)
        for _ in range(100):
            r2 = r * r
            f = self._law(r) - rdc
            lo = np.where(f <= 0, r, lo)
            hi = np.where(f >= 0, r, hi)
            d = (1 + 3 * self.k1 * r2 + 5 * self.k2 * r2 * r2) / self.norm
            new = r - f / np.where(d > 1e-300, d, 1.0)
            new = np.where((new > lo) & (new < hi) & (d > 1e-300), new, 0.5 * (lo + hi))
            done = np.abs(new - r) <= 1e-15 * (1 + r)
            r = new
            if done.all():
                break
        ok &= np.abs(self._law(r) - rdc) <= 1e-12 * (1 + rdc)
        ratio = np.where(rd > 1e-300, r / np.where(rd > 1e-300, rd, 1.0), self.norm)
        right = self.params["eye"] == "right"
        s = self._centre(np.asarray(right), size) + gx * ratio * h / (2.0 * w)
        t = 0.5 * (gy * ratio + 1.0)
        half = (s >= 0.5 - 1e-12) if right else (s <= 0.5 + 1e-12)
        st = np.stack([s, t], axis=-1)
        return _inside(st, ok & half)
