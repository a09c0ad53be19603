"""Full-sphere and cylindrical layouts: curved panorama (29), equirectangular (31), cube map (35).

Directions are in the OpenCV camera frame (+X right, +Y down, +Z forward). Pure numpy.
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError
from toolkit.projection.base import (
    PerspectiveModel, _inside, _size, as_points, finite_rows, mask_rows, normalize,
)

__all__ = ["CurvedPanorama", "Equirectangular", "CubeMap", "CUBE_FACES"]


def _prep_dirs(dirs):
    v = as_points(dirs, 3, "dirs")
    return normalize(mask_rows(v, finite_rows(v)))


class CurvedPanorama(PerspectiveModel):
    """Curved (cylindrical) panorama, [F] eq. (29).

    ``f' = (Ω_h (s - 1/2), H (t - 1/2))``, ``v = normalize(sin f'x, f'y, cos f'x)`` with ``H`` the screen
    height over its radius (``height``; 0 = square pixels, ``H = Ω_h * height_px / width_px``).
    """

    name = "panorama"
    PARAMS = {
        "fov": ("float", 180.0, "horizontal angle of view Ω_h, degrees, (0, 360]"),
        "height": ("float", 0.0, "screen height / radius; 0 = square pixels"),
    }

    def __init__(self, fov=180.0, height=0.0):
        fov, height = float(fov), float(height)
        if not 0.0 < fov <= 360.0:
            raise InputError(f"panorama: fov={fov} must be in (0, 360]")
        if height < 0:
            raise InputError(f"panorama: height={height} must be >= 0 (0 = square pixels)")
        super().__init__(fov=fov, height=height)
        self.omega = np.radians(fov)

    def _h(self, size):
        w, h = _size(size)
        return self.params["height"] or self.omega * h / w

    def unproject(self, st, size):
        st = as_points(st, 2, "st")
        fx = self.omega * (st[..., 0] - 0.5)
        fy = self._h(size) * (st[..., 1] - 0.5)
        ok = np.isfinite(fx) & np.isfinite(fy)
        v = np.stack([np.sin(fx), fy, np.cos(fx)], axis=-1)
        return normalize(np.where(ok[..., None], v, 0.0), ok)

    def project(self, dirs, size):
        v, ok = _prep_dirs(dirs)
        rho = np.hypot(v[..., 0], v[..., 2])
        ok &= rho > 1e-300
        fx = np.arctan2(v[..., 0], v[..., 2])
        fy = v[..., 1] / np.where(ok, rho, 1.0)
        st = np.stack([fx / self.omega + 0.5, fy / self._h(size) + 0.5], axis=-1)
        return _inside(st, ok)


class Equirectangular(PerspectiveModel):
    """Equirectangular (latitude/longitude), [F] eq. (31), the layout of ffmpeg's ``v360`` ``e``.

    Longitude ``λ = hfov (s - 1/2)``, polar angle from the zenith ``φ = π/2 + vfov (t - 1/2)``::

        v = (sin λ sin φ, -cos φ, cos λ sin φ)

    so the picture centre looks along +Z, row 0 is the zenith (-Y) for the full 360x180 map.
    """

    name = "equirect"
    PARAMS = {
        "hfov": ("float", 360.0, "longitude span, degrees, (0, 360]"),
        "vfov": ("float", 180.0, "latitude span, degrees, (0, 180]"),
    }

    def __init__(self, hfov=360.0, vfov=180.0):
        hfov, vfov = float(hfov), float(vfov)
        if not 0.0 < hfov <= 360.0:
            raise InputError(f"equirect: hfov={hfov} must be in (0, 360]")
        if not 0.0 < vfov <= 180.0:
            raise InputError(f"equirect: vfov={vfov} must be in (0, 180]")
        super().__init__(hfov=hfov, vfov=vfov)
        self.hf, self.vf = np.radians(hfov), np.radians(vfov)

    def unproject(self, st, size):
        st = as_points(st, 2, "st")
        lam = self.hf * (st[..., 0] - 0.5)
        phi = np.pi / 2 + self.vf * (st[..., 1] - 0.5)
        ok = np.isfinite(lam) & np.isfinite(phi)
        sp = np.sin(phi)
        v = np.stack([np.sin(lam) * sp, -np.cos(phi), np.cos(lam) * sp], axis=-1)
        return normalize(np.where(ok[..., None], v, 0.0), ok)

    def project(self, dirs, size):
        v, ok = _prep_dirs(dirs)
        rho = np.hypot(v[..., 0], v[..., 2])
        # at the poles every longitude is the same direction: take 0 (atan2(-0, -0) would be -pi)
        lam = np.where(rho > 1e-12, np.arctan2(v[..., 0], v[..., 2]), 0.0)
        phi = np.arctan2(rho, -v[..., 1])
        st = np.stack([lam / self.hf + 0.5, (phi - np.pi / 2) / self.vf + 0.5], axis=-1)
        return _inside(st, ok)


#: unit face axis and the in-face (u right, v down) axes of every cube face, ffmpeg v360 convention:
#: a face pixel at (uf, vf) in [-1, 1]^2 looks along ``axis + uf * u + vf * v``
CUBE_FACES = {
    "r": ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
    "l": ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
    "u": ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    "d": ((0, 1, 0), (1, 0, 0), (0, 0, -1)),
    "f": ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
    "b": ((0, 0, -1), (-1, 0, 0), (0, 1, 0)),
}


class CubeMap(PerspectiveModel):
    """Cube map with the six faces side by side ([F] eq. (35)), face ``i = floor(6 s)``.

    The default face order ``rludfb`` (right, left, up, down, front, back) and the face orientations
    are those of ffmpeg's ``v360`` filter ``c6x1`` layout with ``out_forder=rludfb`` and
    ``out_frot=000000`` (its camera frame is ours: +X right, +Y down, +Z forward). ``order`` takes any
    permutation of ``rludfb``, like ffmpeg's ``in_forder``/``out_forder``.
    """

    name = "cubemap"
    PARAMS = {"order": ("str", "rludfb", "the six faces left to right (permutation of rludfb)")}

    def __init__(self, order="rludfb"):
        order = str(order).lower()
        if sorted(order) != sorted("rludfb"):
            raise InputError(f"cubemap: order={order!r} must be a permutation of 'rludfb'")
        super().__init__(order=order)
        self.axes = np.array([CUBE_FACES[c] for c in order], dtype=np.float64)  # (6, 3 [axis,u,v], 3)
        # the largest s that unproject() still puts on face i (a face's right edge is its own)
        self.s_hi = np.empty(6)
        for i in range(6):
            x = np.nextafter((i + 1) / 6.0, 0.0)
            while np.floor(6.0 * x) > i:
                x = np.nextafter(x, 0.0)
            self.s_hi[i] = x

    def unproject(self, st, size):
        st = as_points(st, 2, "st")
        ok = finite_rows(st)
        st = np.where(ok[..., None], st, 0.0)
        x = 6.0 * st[..., 0]
        face = np.clip(np.floor(x), 0, 5).astype(np.intp)
        uf = 2.0 * (x - face) - 1.0
        vf = 2.0 * st[..., 1] - 1.0
        ax = self.axes[face]
        v = ax[..., 0, :] + uf[..., None] * ax[..., 1, :] + vf[..., None] * ax[..., 2, :]
        return normalize(v, ok)

    def project(self, dirs, size):
        v, ok = _prep_dirs(dirs)
        a = np.abs(v)
        # the face whose axis has the largest component (ties: x before y before z)
        big = np.argmax(a, axis=-1)
        comp = np.take_along_axis(v, big[..., None], axis=-1)[..., 0]
        letters = np.array([["l", "r"], ["u", "d"], ["b", "f"]])
        pos = (comp > 0).astype(np.intp)
        st = np.zeros(v.shape[:-1] + (2,))
        for i, c in enumerate(self.order_letters()):
            axis, u, w = (np.array(t, dtype=np.float64) for t in CUBE_FACES[c])
            axi = int(np.argmax(np.abs(axis)))
            sel = (big == axi) & (letters[axi][pos] == c)
            den = v @ axis
            den = np.where(sel & (den > 0), den, 1.0)
            uf = (v @ u) / den
            vf = (v @ w) / den
            s_face = np.minimum((i + 0.5 * (uf + 1.0)) / 6.0, self.s_hi[i])
            st[..., 0] = np.where(sel, s_face, st[..., 0])
            st[..., 1] = np.where(sel, 0.5 * (vf + 1.0), st[..., 1])
        return _inside(st, ok)

    def order_letters(self):
        return self.params["order"]
