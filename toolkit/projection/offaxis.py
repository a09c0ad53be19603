"""Off-axis planar screen for a head-tracked viewer (a CAVE wall given by its corners).

The screen is the parallelogram with corners ``tl`` (top left), ``bl`` (bottom left), ``br`` (bottom
right) as the viewer sees it; the fourth corner is ``tr = tl + br - bl``. A picture point is
``P(s, t) = tl + s (tr - tl) + t (bl - tl)`` and its direction is ``normalize(P - eye)``.

Corners and eye are given in one frame (metres); the directions come out in that frame: pass
world-frame corners and the tracked eye to get world-frame directions for the rasterizer.
Spec: ``offaxis:tl=-1/-1/1,bl=-1/1/1,br=1/1/1,eye=0/0/0`` (vectors with ``/``). Pure numpy.
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError
from toolkit.projection.base import PerspectiveModel, _inside, as_points, finite_rows, normalize

__all__ = ["OffAxisScreen"]


class OffAxisScreen(PerspectiveModel):
    """See the module docstring."""

    name = "offaxis"
    PARAMS = {"tl": ("vec3", (-1.0, -1.0, 1.0), "top-left corner"),
              "bl": ("vec3", (-1.0, 1.0, 1.0), "bottom-left corner"),
              "br": ("vec3", (1.0, 1.0, 1.0), "bottom-right corner"),
              "eye": ("vec3", (0.0, 0.0, 0.0), "eye position")}

    def __init__(self, tl=(-1.0, -1.0, 1.0), bl=(-1.0, 1.0, 1.0), br=(1.0, 1.0, 1.0), eye=(0.0, 0.0, 0.0)):
        vals = {}
        for key, v in (("tl", tl), ("bl", bl), ("br", br), ("eye", eye)):
            arr = np.asarray(v, dtype=np.float64).reshape(-1)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                raise InputError(f"offaxis: {key}={v!r} must be three finite numbers")
            vals[key] = tuple(float(x) for x in arr)
        super().__init__(**vals)
        self.tl, self.bl, self.br, self.eye = (np.array(vals[k]) for k in ("tl", "bl", "br", "eye"))
        self.u = self.br - self.bl  # along s
        self.v = self.bl - self.tl  # along t
        self.normal = np.cross(self.u, self.v)
        area = np.linalg.norm(self.normal)
        if area < 1e-12 * max(1.0, np.dot(self.u, self.u) + np.dot(self.v, self.v)):
            raise InputError("offaxis: the corners tl, bl, br are collinear (the screen has no area)")
        self.normal = self.normal / area
        self.dist = float(np.dot(self.tl - self.eye, self.normal))
        if abs(self.dist) < 1e-9:
            raise InputError(f"offaxis: eye={vals['eye']} lies in the screen plane")
        gram = np.array([[self.u @ self.u, self.u @ self.v], [self.u @ self.v, self.v @ self.v]])
        self.gram_inv = np.linalg.inv(gram)

    def with_eye(self, eye) -> "OffAxisScreen":
        """The same screen seen from another (tracked) eye position."""
        return OffAxisScreen(self.params["tl"], self.params["bl"], self.params["br"], eye)

    def unproject(self, st, size):
        st = as_points(st, 2, "st")
        ok = finite_rows(st)
        st = np.where(ok[..., None], st, 0.0)
        p = self.tl + st[..., :1] * self.u + st[..., 1:] * self.v
        return normalize(p - self.eye, ok)

    def project(self, dirs, size):
        v = as_points(dirs, 3, "dirs")
        v, ok = normalize(np.where(finite_rows(v)[..., None], v, 0.0))
        den = v @ self.normal
        ok &= den * np.sign(self.dist) > 1e-12
        lam = self.dist / np.where(ok, den, 1.0)
        q = self.eye + lam[..., None] * v - self.tl
        rhs = np.stack([q @ self.u, q @ self.v], axis=-1)
        st = rhs @ self.gram_inv.T
        return _inside(st, ok)
