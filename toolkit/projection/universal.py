"""The universal perspective of [F] eq. (23)–(25), with the exact inverse, and its named presets.

Parameters: angle of view ``fov`` (Ω, degrees), ``k`` in [-1, 1] (1 gnomonic, 0.5 stereographic,
0 equidistant, -0.5 equisolid, -1 orthographic), ``l`` in [0, 1] (0 cylindrical, 1 spherical) and
``s`` in [0.8, 1] (anamorphic correction, active when ``l < 1``). With ``h = Ω/2`` and
``m = l (1 - s) + s``:

picture -> direction (24)::

    R = sqrt(fx^2 + l fy^2)
    theta = atan(tan(k h) R) / k   (k > 0),   h R   (k = 0),   asin(sin(k h) R) / k   (k < 0)
    v = normalize(fx sin(theta)/R, fy sin(theta)/R / m, cos(theta))

direction -> picture, the exact inverse of (24) (the seed's printed (25) applies ``m`` after computing
theta, which is not the inverse when ``l < 1`` and ``s < 1``): scale ``w = (vx, m vy, vz)`` first, then::

    theta = atan2(sqrt(wx^2 + l wy^2), wz)
    R = tan(k theta) / tan(k h)   (k > 0),   theta / h   (k = 0),   sin(k theta) / sin(k h)   (k < 0)
    f = (wx, wy) R / sqrt(wx^2 + l wy^2)

Limits (23): ``Ω <= 180° / max(|k|, 1/2)``, strictly below it for ``k >= 1/2`` (tan(k h) is infinite
there). For ``|k| < 1e-5`` both directions use the series in ``k^2`` (error ``O(k^4)``, far below
float64 rounding), so the model is continuous through ``k = 0``. Pure numpy.
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError
from toolkit.projection.base import AOV_TYPES, ViewModel

__all__ = [
    "UniversalModel", "Rectilinear", "Stereographic", "Equidistant", "Equisolid", "Orthographic",
    "SERIES_K", "fov_max_deg",
]

#: below this |k| the k -> 0 series is used
SERIES_K = 1e-5
_R_SMALL = 1e-12


def fov_max_deg(k: float) -> float:
    """Ω_max of eq. (23) in degrees: ``180 / max(|k|, 1/2)`` (exclusive for ``k >= 1/2``)."""
    return 180.0 / max(abs(float(k)), 0.5)


def theta_of_r(r, k: float, h: float):
    """Incidence ``theta(R)`` of eq. (24); returns ``(theta, valid)`` (valid: defined and ``<= pi``)."""
    r = np.asarray(r, dtype=np.float64)
    if abs(k) < SERIES_K:
        c = (1.0 - r * r) * (k * h) ** 2
        theta = r * h * (1.0 + (c / 3.0 if k >= 0 else -c / 6.0))
        ok = np.ones(r.shape, dtype=bool)
    elif k > 0:
        theta = np.arctan(np.tan(k * h) * r) / k
        ok = np.ones(r.shape, dtype=bool)
    else:
        x = np.sin(k * h) * r
        ok = np.abs(x) <= 1.0 + 1e-14  # asin argument just above 1 by rounding: clipped, beyond: masked
        theta = np.arcsin(np.clip(x, -1.0, 1.0)) / k
    ok &= np.isfinite(theta) & (theta <= np.pi * (1.0 + 1e-15))
    return np.where(ok, np.minimum(theta, np.pi), 0.0), ok


def dtheta_dr0(k: float, h: float) -> float:
    """``d theta / d R`` at ``R = 0`` (the limit of ``sin(theta) / R`` at the centre pixel)."""
    if abs(k) < SERIES_K:
        c = (k * h) ** 2
        return h * (1.0 + (c / 3.0 if k >= 0 else -c / 6.0))
    if k > 0:
        return float(np.tan(k * h) / k)
    return float(np.sin(k * h) / k)


def r_of_theta(theta, k: float, h: float):
    """Inverse of :func:`theta_of_r`; returns ``(R, valid)``."""
    theta = np.asarray(theta, dtype=np.float64)
    if abs(k) < SERIES_K:
        c = k * k * (theta * theta - h * h)
        r = theta / h * (1.0 + (c / 3.0 if k >= 0 else -c / 6.0))
        ok = np.ones(theta.shape, dtype=bool)
    elif k > 0:
        ok = k * theta < np.pi / 2
        r = np.tan(np.where(ok, k * theta, 0.0)) / np.tan(k * h)
    else:
        ok = -k * theta <= np.pi / 2 * (1.0 + 1e-15)
        r = np.sin(np.where(ok, k * theta, 0.0)) / np.sin(k * h)
    ok &= np.isfinite(r)
    return np.where(ok, r, 0.0), ok


class UniversalModel(ViewModel):
    """[F]'s universal perspective (Ω, k, l, s); see the module docstring.

    Examples
    --------
    >>> m = UniversalModel(fov=270, k=0.32, l=0.62, s=0.86)
    >>> d, ok = m.unproject([[0.5, 0.5], [0.9, 0.3]], (1920, 1080))
    >>> st, ok2 = m.project(d, (1920, 1080))
    >>> bool(ok.all() and ok2.all()), bool(abs(st - [[0.5, 0.5], [0.9, 0.3]]).max() < 1e-12)
    (True, True)
    """

    name = "universal"
    PARAMS = {
        "fov": ("float", 180.0, "angle of view Ω, degrees, along the AOV type's axis"),
        "k": ("float", 0.0, "1 gnomonic, 0.5 stereographic, 0 equidistant, -0.5 equisolid, -1 orthographic"),
        "l": ("float", 1.0, "0 cylindrical .. 1 spherical"),
        "s": ("float", 1.0, "anamorphic correction in [0.8, 1] (active when l < 1)"),
        "fov_type": ("choice", "horizontal", AOV_TYPES),
    }

    def __init__(self, fov=180.0, k=0.0, l=1.0, s=1.0, fov_type="horizontal"):  # noqa: E741
        fov, k, l, s = float(fov), float(k), float(l), float(s)  # noqa: E741
        if not -1.0 <= k <= 1.0:
            raise InputError(f"{self.name}: k={k} is outside [-1, 1]")
        if not 0.0 <= l <= 1.0:
            raise InputError(f"{self.name}: l={l} is outside [0, 1]")
        if not 0.8 <= s <= 1.0:
            raise InputError(f"{self.name}: s={s} is outside [0.8, 1]")
        fmax = fov_max_deg(k)
        if k >= 0.5 and not 0.0 < fov < fmax:
            raise InputError(f"{self.name}: fov={fov} must be in (0, {fmax:g}) for k={k:g} (tan(k fov/2) is infinite at {fmax:g})")
        if not 0.0 < fov <= (fmax if k < 0.5 else 360.0):
            raise InputError(f"{self.name}: fov={fov} must be in (0, {min(fmax, 360.0):g}] for k={k:g}")
        if fov_type not in AOV_TYPES:
            raise InputError(f"{self.name}: fov_type={fov_type!r} unknown (allowed: {', '.join(AOV_TYPES)})")
        super().__init__(fov=fov, k=k, l=l, s=s, fov_type=fov_type)
        self.k, self.l, self.s = k, l, s
        self.h = np.radians(fov) / 2.0
        self.m = l * (1.0 - s) + s
        self.t0 = dtheta_dr0(k, self.h)

    def _unproject_f(self, f):
        fx, fy = f[..., 0], f[..., 1]
        r = np.sqrt(fx * fx + self.l * fy * fy)
        theta, ok = theta_of_r(r, self.k, self.h)
        small = r < _R_SMALL
        sin_over_r = np.where(small, self.t0, np.sin(theta) / np.where(small, 1.0, r))
        v = np.stack([fx * sin_over_r, fy * sin_over_r / self.m, np.cos(theta)], axis=-1)
        return v, ok

    def _project_f(self, v):
        wx, wy, wz = v[..., 0], self.m * v[..., 1], v[..., 2]
        rho = np.sqrt(wx * wx + self.l * wy * wy)
        n = np.sqrt(rho * rho + wz * wz)
        ok = n > 0
        n = np.where(ok, n, 1.0)
        theta = np.arctan2(rho, wz)
        r, okr = r_of_theta(theta, self.k, self.h)
        ok &= okr
        near = rho <= _R_SMALL * n  # theta ~ 0 or ~ pi: use the limit of R / rho
        axis = np.hypot(wx, wy) <= _R_SMALL * n  # on the optical axis (front or back)
        ring = axis & (wz <= 0)  # theta = pi: the back point maps to a ring; pick its +x point
        # theta ~ pi off the axis happens only for l ~ 0 (rho ~ sqrt(l) |wy|): f_y would be ~1/sqrt(l)
        ok &= ~(near & ~axis & (wz <= 0))
        ratio = np.where(near, 1.0 / (self.t0 * n), r / np.where(near, 1.0, rho))
        fx = np.where(ring, r, wx * ratio)
        fy = np.where(ring, 0.0, wy * ratio)
        if self.l == 0.0:
            ok &= ~ring  # cylindrical: straight back is not reached
        f = np.stack([fx, fy], axis=-1)
        return f, ok


class _Preset(UniversalModel):
    K = 0.0
    FOV = 180.0

    def __init__(self, fov=None, fov_type="horizontal"):
        super().__init__(fov=self.FOV if fov is None else fov, k=self.K, l=1.0, s=1.0, fov_type=fov_type)
        self.params = {"fov": self.params["fov"], "fov_type": fov_type}


def _preset(cls_name, name, k, fov, doc):
    params = {
        "fov": ("float", fov, "angle of view, degrees"),
        "fov_type": ("choice", "horizontal", AOV_TYPES),
    }
    return type(cls_name, (_Preset,), {"name": name, "K": k, "FOV": fov, "PARAMS": params, "__doc__": doc})


Rectilinear = _preset("Rectilinear", "rectilinear", 1.0, 90.0, "Gnomonic (pinhole), eq. (28): universal k=1.")
Stereographic = _preset("Stereographic", "stereographic", 0.5, 180.0, "Stereographic fisheye: universal k=0.5.")
Equidistant = _preset("Equidistant", "fisheye", 0.0, 180.0, "Equidistant fisheye (angle proportional to radius): k=0.")
Equisolid = _preset("Equisolid", "equisolid", -0.5, 180.0, "Equisolid (equal-area) fisheye: k=-0.5.")
Orthographic = _preset("Orthographic", "orthographic", -1.0, 180.0, "Orthographic fisheye: k=-1.")
