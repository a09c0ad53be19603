"""Pinhole lens math: throw ratio, field of view and the camera matrix. numpy only.

Throw ratio = throw distance / picture width (at zero lens shift). With square pixels the focal
length in pixels is ``fx = fy = throw_ratio * width``. Fields of view are measured through the
optical axis for a centred picture (no shift): ``fov_h = 2 atan(width / (2 fx))``, vertical with
the height, diagonal with ``sqrt(width^2 + height^2)``.

Lens shift ``(shift_x, shift_y)`` is in fractions of the picture width and height; +x moves the
picture right and +y moves it up (as projector menus do), so the principal point is
``cx = W/2 - shift_x W``, ``cy = H/2 + shift_y H`` in pixel units where pixel ``i`` covers
``[i, i+1)`` and its centre is ``i + 0.5``.
"""

from __future__ import annotations

import numpy as np

FOV_TYPES = ("horizontal", "vertical", "diagonal")


def _extent(resolution, fov_type: str) -> float:
    w, h = float(resolution[0]), float(resolution[1])
    if fov_type == "horizontal":
        return w
    if fov_type == "vertical":
        return h
    if fov_type == "diagonal":
        return float(np.hypot(w, h))
    raise ValueError(f"fov_type {fov_type!r} not in {FOV_TYPES}")


def focal_px_from_fov(fov_deg: float, resolution, fov_type: str = "horizontal") -> float:
    """Focal length in pixels for a field of view (degrees, 0 < fov < 180) across ``fov_type``.

    >>> round(focal_px_from_fov(90.0, (1000, 500)), 9)
    500.0
    """
    if not 0.0 < fov_deg < 180.0:
        raise ValueError(f"fov_deg {fov_deg} outside (0, 180)")
    return float(_extent(resolution, fov_type) / (2.0 * np.tan(np.radians(fov_deg) / 2.0)))


def fov_from_focal_px(focal_px: float, resolution, fov_type: str = "horizontal") -> float:
    """Field of view in degrees across ``fov_type`` for a focal length in pixels."""
    return float(np.degrees(2.0 * np.arctan(_extent(resolution, fov_type) / (2.0 * focal_px))))


def throw_ratio_from_fov(fov_deg: float, resolution, fov_type: str = "horizontal") -> float:
    """Throw ratio (distance / width) of a field of view; depends on the aspect unless horizontal.

    >>> round(throw_ratio_from_fov(90.0, (1920, 1080)), 12)
    0.5
    """
    return focal_px_from_fov(fov_deg, resolution, fov_type) / float(resolution[0])


def fov_from_throw_ratio(throw_ratio: float, resolution, fov_type: str = "horizontal") -> float:
    """Field of view in degrees across ``fov_type`` of a throw ratio.

    >>> round(fov_from_throw_ratio(0.5, (1920, 1080)), 9)
    90.0
    """
    if not throw_ratio > 0:
        raise ValueError(f"throw_ratio {throw_ratio} must be > 0")
    return fov_from_focal_px(throw_ratio * float(resolution[0]), resolution, fov_type)


def camera_matrix(throw_ratio: float, resolution, shift=(0.0, 0.0)) -> np.ndarray:
    """(3, 3) float64 intrinsic matrix ``K`` for OpenCV's projector frame (+X right, +Y down).

    ``fx = fy = throw_ratio * W``, ``cx = W/2 - shift_x W``, ``cy = H/2 + shift_y H``.

    >>> camera_matrix(1.0, (100, 50), (0.0, 0.5)).tolist()
    [[100.0, 0.0, 50.0], [0.0, 100.0, 50.0], [0.0, 0.0, 1.0]]
    """
    w, h = float(resolution[0]), float(resolution[1])
    f = float(throw_ratio) * w
    return np.array([
        [f, 0.0, w / 2.0 - float(shift[0]) * w],
        [0.0, f, h / 2.0 + float(shift[1]) * h],
        [0.0, 0.0, 1.0],
    ])
