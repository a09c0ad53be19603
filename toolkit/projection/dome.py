"""Full dome (domemaster), [F] eq. (30), with compression, tilt, view offset and the radial mask.

The seed writes (30) in a GL frame (y up, the front of the dome toward -z). In our OpenCV frame
(+X right, +Y down, +Z forward), with ``g = (2 st - 1) * aov_scale`` (``fov_type=vertical`` by
default: the dome circle fills the picture height)::

    theta = |g| (90° + Ω_c)
    w = (g_x sin(theta)/|g|, -cos(theta), g_y sin(theta)/|g|)        # unit; zenith = -Y
    v = normalize(w - (0, 0, o))                                      # eye moved o radii to the front
    v' = Rx(-tilt) v                                                  # tilt the zenith toward +Z

The picture centre is the zenith, the bottom of the circle the front (+Z) and picture-right is +X:
the usual domemaster orientation. Pixels outside the circle ``|g| > 1`` are invalid (the binary form
of the radial mask ``pstep(1 - |g|)``; :meth:`FullDome.coverage` gives the one-pixel ramp).
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError
from toolkit.projection.base import AOV_TYPES, ViewModel, _size, aov_scale, as_points

__all__ = ["FullDome"]


class FullDome(ViewModel):
    """Domemaster picture of a dome; see the module docstring."""

    name = "dome"
    PARAMS = {
        "compression": ("float", 0.0, "Ω_c, degrees: the rim is at 90 + Ω_c from the zenith, (-90, 90]"),
        "tilt": ("float", 0.0, "degrees, the zenith tilted toward the front (+Z)"),
        "offset": ("float", 0.0, "view offset toward the front, dome radii, (-1, 1)"),
        "fov_type": ("choice", "vertical", AOV_TYPES),
    }

    def __init__(self, compression=0.0, tilt=0.0, offset=0.0, fov_type="vertical"):
        compression, tilt, offset = float(compression), float(tilt), float(offset)
        if not -90.0 < compression <= 90.0:
            raise InputError(f"dome: compression={compression} must be in (-90, 90]")
        if not -1.0 < offset < 1.0:
            raise InputError(f"dome: offset={offset} must be in (-1, 1) dome radii")
        if fov_type not in AOV_TYPES:
            raise InputError(f"dome: fov_type={fov_type!r} unknown (allowed: {', '.join(AOV_TYPES)})")
        super().__init__(compression=compression, tilt=tilt, offset=offset, fov_type=fov_type)
        self.theta_max = np.radians(90.0 + compression)
        a = np.radians(tilt)
        self.ca, self.sa = np.cos(a), np.sin(a)
        self.o = offset

    def _unproject_f(self, g):
        r = np.hypot(g[..., 0], g[..., 1])
        ok = r <= 1.0 + 1e-12  # the rim, up to rounding
        theta = r * self.theta_max
        small = r < 1e-12
        s_over = np.where(small, self.theta_max, np.sin(theta) / np.where(small, 1.0, r))
        x, y, z = g[..., 0] * s_over, -np.cos(theta), g[..., 1] * s_over - self.o
        yt = y * self.ca + z * self.sa
        zt = -y * self.sa + z * self.ca
        return np.stack([x, yt, zt], axis=-1), ok

    def _project_f(self, v):
        x, yt, zt = v[..., 0], v[..., 1], v[..., 2]
        y = yt * self.ca - zt * self.sa
        z = yt * self.sa + zt * self.ca
        o = self.o
        lam = -o * z + np.sqrt(np.maximum(o * o * z * z - o * o + 1.0, 0.0))
        wx, wy, wz = lam * x, lam * y, lam * z + o
        n = np.sqrt(wx * wx + wy * wy + wz * wz)
        n = np.where(n > 0, n, 1.0)
        wx, wy, wz = wx / n, wy / n, wz / n
        rho = np.hypot(wx, wz)
        theta = np.arctan2(rho, -wy)
        r = theta / self.theta_max
        ok = (lam > 0) & (r <= 1.0 + 1e-12)
        axis = rho < 1e-300
        ring = axis & (wy > 0)  # the nadir of a 360-degree dome: a ring, pick its +x point
        ratio = r / np.where(axis, 1.0, rho)
        gx = np.where(ring, r, np.where(axis, 0.0, wx * ratio))
        gy = np.where(axis, 0.0, wz * ratio)
        return np.stack([gx, gy], axis=-1), ok

    def coverage(self, st, size):
        """``(...)`` float64 radial mask ``pstep(1 - |g|)`` with a one-pixel ramp across the rim."""
        st = as_points(st, 2, "st")
        g = self.st_to_f(st, size)
        r = np.hypot(g[..., 0], g[..., 1])
        # |g| changes by about 2 * scale / pixels per pixel
        w, h = _size(size)
        sc = aov_scale(self.fov_type(), size)
        dr = 2.0 * max(sc[0] / w, sc[1] / h) * np.sqrt(2.0)
        return np.clip((1.0 - r) / dr + 0.5, 0.0, 1.0)
