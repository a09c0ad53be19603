"""Projector and viewer poses: ``world_from_projector`` (4, 4) from the three forms of a venue file.

Frames
------
World: right-handed, metres, +Z up. Projector (and viewer) frame: OpenCV's, +X picture-right,
+Y picture-down, +Z along the optical axis. ``world_from_projector`` maps projector-frame points
to world points: its columns are the world directions of the projector's +X, +Y, +Z axes and its
position.

Conventions
-----------
look_at form
    ``forward = normalize(look_at - position)``; ``up`` is a hint for picture-up: it only has to be
    non-zero and not parallel to ``forward`` (more than :data:`MIN_UP_ANGLE_DEG` away); the
    component along ``forward`` is removed (Gram-Schmidt).
yaw/pitch/roll form
    ``yaw_deg = pitch_deg = 0`` looks along world +Y with picture-up = world +Z. ``yaw_deg`` turns
    the optical axis counter-clockwise about world +Z (seen from above: +90 looks along -X);
    ``pitch_deg`` raises it towards +Z (+90 looks straight up; picture-up then points backwards,
    along the yawed -Y); applied yaw first, then pitch, then roll. Forward is
    ``(-sin yaw cos pitch, cos yaw cos pitch, sin pitch)``, picture-right ``(cos yaw, sin yaw, 0)``.
roll_deg (both forms)
    rotation about the optical axis, right-handed about the projector's +Z: a positive roll turns
    the picture clockwise as seen from behind the projector (picture-right moves towards
    picture-down).
matrix form
    a 4x4 rigid transform: last row ``[0, 0, 0, 1]``, rotation orthonormal within
    :data:`RIGID_TOL` and ``det = +1`` (no mirror image); it is re-orthonormalized exactly (polar
    decomposition) so typed-in values such as 0.7071 are accepted.

Only numpy is imported here.
"""

from __future__ import annotations

import numpy as np

MIN_UP_ANGLE_DEG = 1.0
RIGID_TOL = 1e-4
MIN_LOOK_DISTANCE_M = 1e-6


class PoseError(ValueError):
    """A degenerate pose; ``key`` names the offending key of the pose mapping."""

    def __init__(self, message: str, key: str | None = None, allowed: str | None = None):
        super().__init__(message)
        self.key = key
        self.allowed = allowed


def _vec(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise PoseError(f"{name} must be 3 finite numbers", key=name)
    return a


def frame_from_axes(right: np.ndarray, down: np.ndarray, forward: np.ndarray, position) -> np.ndarray:
    """Assemble ``world_from_camera`` (4, 4) float64 from the world directions of +X, +Y, +Z."""
    m = np.eye(4)
    m[:3, 0] = right
    m[:3, 1] = down
    m[:3, 2] = forward
    m[:3, 3] = position
    return m


def roll_about_optical_axis(roll_deg: float) -> np.ndarray:
    """(3, 3) rotation about the camera +Z; applied on the right: ``R_world_from_cam @ roll``."""
    c, s = np.cos(np.radians(roll_deg)), np.sin(np.radians(roll_deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def world_from_look_at(position, look_at, up=(0.0, 0.0, 1.0), roll_deg: float = 0.0) -> np.ndarray:
    """(4, 4) float64 ``world_from_projector`` looking from ``position`` at ``look_at``.

    >>> m = world_from_look_at([0, 0, 0], [0, 1, 0], [0, 0, 1])
    >>> m[:3, 2].tolist(), m[:3, 1].tolist()   # forward +Y, picture-down -Z
    ([0.0, 1.0, 0.0], [0.0, 0.0, -1.0])
    """
    p = _vec(position, "position")
    t = _vec(look_at, "look_at")
    u = _vec(up, "up")
    d = t - p
    dist = float(np.linalg.norm(d))
    if dist < MIN_LOOK_DISTANCE_M:
        raise PoseError("look_at equals position: the view direction is undefined", key="look_at",
                        allowed="a point different from position")
    f = d / dist
    un = float(np.linalg.norm(u))
    if un < 1e-12:
        raise PoseError("up has zero length", key="up", allowed="a non-zero vector not parallel to the view direction")
    u = u / un
    sin_angle = float(np.linalg.norm(np.cross(f, u)))
    if sin_angle < np.sin(np.radians(MIN_UP_ANGLE_DEG)):
        raise PoseError(
            f"up {np.round(u, 6).tolist()} is parallel to the view direction {np.round(f, 6).tolist()}",
            key="up", allowed=f"a vector at least {MIN_UP_ANGLE_DEG:g} deg away from the view direction")
    r = np.cross(f, u)
    r /= np.linalg.norm(r)
    true_up = np.cross(r, f)
    rot = np.stack([r, -true_up, f], axis=1) @ roll_about_optical_axis(roll_deg)
    return frame_from_axes(rot[:, 0], rot[:, 1], rot[:, 2], p)


def world_from_yaw_pitch_roll(position, yaw_deg: float = 0.0, pitch_deg: float = 0.0,
                              roll_deg: float = 0.0) -> np.ndarray:
    """(4, 4) float64 ``world_from_projector`` from yaw, pitch, roll in degrees (see module doc).

    >>> m = world_from_yaw_pitch_roll([0, 0, 0], 90, 0, 0)
    >>> np.round(m[:3, 2], 12).tolist()   # yaw +90: looks along -X
    [-1.0, 0.0, 0.0]
    """
    p = _vec(position, "position")
    for name, v in (("yaw_deg", yaw_deg), ("pitch_deg", pitch_deg), ("roll_deg", roll_deg)):
        if not np.isfinite(v):
            raise PoseError(f"{name} must be finite", key=name)
    y, pt = np.radians(yaw_deg), np.radians(pitch_deg)
    f = np.array([-np.sin(y) * np.cos(pt), np.cos(y) * np.cos(pt), np.sin(pt)])
    r = np.array([np.cos(y), np.sin(y), 0.0])
    up = np.cross(r, f)
    rot = np.stack([r, -up, f], axis=1) @ roll_about_optical_axis(roll_deg)
    return frame_from_axes(rot[:, 0], rot[:, 1], rot[:, 2], p)


def rigid_from_matrix(matrix, *, key: str = "world_from_projector", allow_scale: bool = False) -> np.ndarray:
    """Validate a 4x4 rigid (or, with ``allow_scale``, uniformly scaled) transform; return it exact.

    Raises :class:`PoseError` when the last row is not ``[0, 0, 0, 1]``, the rotation part is not
    orthonormal within :data:`RIGID_TOL` (relative, after removing a uniform scale when allowed),
    or it is a reflection (``det < 0``). The returned rotation is the nearest orthonormal one
    (polar decomposition), times the scale when allowed.
    """
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        raise PoseError("must be a 4x4 matrix of finite numbers", key=key)
    if np.max(np.abs(m[3] - [0.0, 0.0, 0.0, 1.0])) > RIGID_TOL:
        raise PoseError(f"last row is {m[3].tolist()}, not [0, 0, 0, 1]", key=key,
                        allowed="a rigid transform with last row [0, 0, 0, 1]")
    r = m[:3, :3]
    det = float(np.linalg.det(r))
    if det <= 0:
        raise PoseError(f"rotation part has determinant {det:.6g} (a reflection or degenerate)", key=key,
                        allowed="a rotation with determinant +1")
    scale = det ** (1.0 / 3.0) if allow_scale else 1.0
    rs = r / scale
    err = float(np.max(np.abs(rs.T @ rs - np.eye(3))))
    if err > RIGID_TOL:
        what = "orthonormal" if not allow_scale else "a uniformly scaled rotation"
        raise PoseError(f"rotation part is not {what} (max |R^T R - I| = {err:.3g})", key=key,
                        allowed=f"orthonormal rotation columns within {RIGID_TOL:g}")
    u, _, vt = np.linalg.svd(rs)
    out = np.eye(4)
    out[:3, :3] = (u @ vt) * scale
    out[:3, 3] = m[:3, 3]
    return out
