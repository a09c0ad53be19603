"""Calibrated lenses as perspective models: a pinhole with distortion, a Kannala–Brandt fisheye.

These wrap the pixel-level lens models (OpenCV's camera matrix and distortion, ``cv2.fisheye``) in
the ``unproject(st, size)`` / ``project(dirs, size)`` vocabulary, so a projector or camera lens from a
calibration gives a perspective map like any other model. Pixel ``(u, v)`` in OpenCV's convention
(the centre of the top-left pixel is ``(0, 0)``) is ``st * (W, H) - 0.5``. The camera matrix is given
for ``calib_size``; another ``size`` scales it. Not in the spec-string registry (their parameters come
from calibration files, not from a short string). Pure numpy.
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError
from toolkit.projection.base import PerspectiveModel, _inside, _size, as_points, finite_rows, normalize
from toolkit.projection.distortion import OpenCVDistortion, SeedDistortion
from toolkit.projection.kannala_brandt import KannalaBrandt

__all__ = ["PinholeCamera", "FisheyeCamera"]


def _scaled(fx, fy, cx, cy, calib_size, size):
    w0, h0 = _size(calib_size)
    w, h = _size(size)
    sx, sy = w / w0, h / h0
    # pixel centres scale about the picture corner: u + 0.5 scales
    return fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5


class PinholeCamera(PerspectiveModel):
    """Pinhole lens with an optional distortion (``OpenCVDistortion`` or ``SeedDistortion``).

    Parameters
    ----------
    camera_matrix : (3, 3) float
        ``K`` in pixels of ``calib_size``.
    calib_size : (int, int)
        ``(width, height)`` the matrix is for.
    distortion : OpenCVDistortion or SeedDistortion, optional
    """

    name = "pinhole_camera"

    def __init__(self, camera_matrix, calib_size, distortion=None):
        k = np.asarray(camera_matrix, dtype=np.float64)
        if k.shape != (3, 3) or not np.all(np.isfinite(k)) or k[0, 0] <= 0 or k[1, 1] <= 0:
            raise InputError(f"camera_matrix must be a finite 3x3 matrix with fx, fy > 0, got {k.tolist()}")
        if distortion is not None and not isinstance(distortion, (OpenCVDistortion, SeedDistortion)):
            raise InputError(f"distortion must be OpenCVDistortion or SeedDistortion, got {type(distortion).__name__}")
        self.K = k
        self.calib_size = _size(calib_size)
        self.distortion = distortion
        self.params = {"K": k.round(12).tolist(), "calib_size": self.calib_size, "distortion": repr(distortion)}

    def spec(self) -> str:
        return f"pinhole_camera(K={self.K.tolist()}, calib_size={self.calib_size}, distortion={self.distortion!r})"

    def intrinsics(self, size):
        """``(fx, fy, cx, cy)`` for a picture of ``size``."""
        k = self.K
        return _scaled(k[0, 0], k[1, 1], k[0, 2], k[1, 2], self.calib_size, size)

    def unproject(self, st, size):
        st = as_points(st, 2, "st")
        w, h = _size(size)
        fx, fy, cx, cy = self.intrinsics(size)
        ok = finite_rows(st)
        st = np.where(ok[..., None], st, 0.0)
        u, v = st[..., 0] * w - 0.5, st[..., 1] * h - 0.5
        xy = np.stack([(u - cx) / fx, (v - cy) / fy], axis=-1)
        if self.distortion is not None:
            xy, ok2 = self.distortion.undistort(xy)
            ok &= ok2
        d = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
        return normalize(d, ok)

    def project(self, dirs, size):
        v = as_points(dirs, 3, "dirs")
        w, h = _size(size)
        fx, fy, cx, cy = self.intrinsics(size)
        ok = finite_rows(v) & (v[..., 2] > 0)
        z = np.where(ok, v[..., 2], 1.0)
        xy = np.where(ok[..., None], v[..., :2] / z[..., None], 0.0)
        if self.distortion is not None:
            jac = self.distortion.jacobian(xy)
            xy_d, ok2 = self.distortion.distort_valid(xy)
            det = jac[..., 0, 0] * jac[..., 1, 1] - jac[..., 0, 1] * jac[..., 1, 0]
            ok &= ok2 & (det > 0)  # beyond the fold the picture point is not this direction's
            xy = xy_d
        st = np.stack([(fx * xy[..., 0] + cx + 0.5) / w, (fy * xy[..., 1] + cy + 0.5) / h], axis=-1)
        return _inside(st, ok)


class FisheyeCamera(PerspectiveModel):
    """A :class:`KannalaBrandt` lens (pixels of ``calib_size``) as a perspective model."""

    name = "fisheye_camera"

    def __init__(self, lens: KannalaBrandt, calib_size):
        if not isinstance(lens, KannalaBrandt):
            raise InputError(f"lens must be a KannalaBrandt, got {type(lens).__name__}")
        self.lens = lens
        self.calib_size = _size(calib_size)
        self.params = {"lens": repr(lens), "calib_size": self.calib_size}

    def spec(self) -> str:
        return f"fisheye_camera({self.lens!r}, calib_size={self.calib_size})"

    def _lens_for(self, size):
        if _size(size) == self.calib_size:
            return self.lens
        l0 = self.lens
        return KannalaBrandt(*_scaled(l0.fx, l0.fy, l0.cx, l0.cy, self.calib_size, size), k=l0.k)

    def unproject(self, st, size):
        st = as_points(st, 2, "st")
        w, h = _size(size)
        uv = st * np.array([w, h], dtype=np.float64) - 0.5
        return self._lens_for(size).unproject(uv)

    def project(self, dirs, size):
        w, h = _size(size)
        uv, ok = self._lens_for(size).project(dirs)
        return _inside((uv + 0.5) / np.array([w, h], dtype=np.float64), ok)
