"""Lighting [S §2.2]: Lambert, Phong and Blinn-Phong per RGB channel; point, directional, spot lights.

numpy twin of ``shaders/shading/lighting.glsl``. One equation per channel:

- ambient ``ka * Ia * base``;
- diffuse (Lambert) ``kd * base * I_i * max(N.L, 0)``;
- specular, only where ``N.L > 0``: Phong ``ks * I_i * max(R.V, 0)^n`` with ``R = 2(N.L)N - L``,
  Blinn-Phong ``ks * I_i * max(N.H, 0)^n`` with ``H = (L + V)^``.

Surfaces are two-sided: a normal facing away from the viewer is flipped first. Lights do not fall off
with distance (as in [S]); a spot light scales by a smooth step between its outer and inner cone.
"""

from __future__ import annotations

import numpy as np

LIGHT_CODES = {"point": 0, "directional": 1, "spot": 2}
REFLECTION_CODES = {"lambert": 0, "phong": 1, "blinn": 2}


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > 0, v / np.where(n > 0, n, 1.0), 0.0)


def light_vectors(light, points_in_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors to the light ``L (n, 3)`` and the intensity factor ``(n,)`` (spot cone, else 1)."""
    p = np.asarray(points_in_world, dtype=np.float64)
    if light.kind == "directional":
        d = _unit(np.asarray(light.direction, dtype=np.float64))
        return np.broadcast_to(-d, p.shape).copy(), np.ones(p.shape[:-1])
    L = _unit(np.asarray(light.position, dtype=np.float64) - p)
    if light.kind == "point":
        return L, np.ones(p.shape[:-1])
    axis = _unit(np.asarray(light.direction, dtype=np.float64))
    c = -(L @ axis)
    c0, c1 = np.cos(np.radians(light.outer_deg)), np.cos(np.radians(light.inner_deg))
    x = np.clip((c - c0) / max(c1 - c0, 1e-12), 0.0, 1.0)
    return L, x * x * (3.0 - 2.0 * x)


def shade(base: np.ndarray, normals: np.ndarray, points_in_world: np.ndarray, eye: np.ndarray,
          material, lights, ambient) -> np.ndarray:
    """Lit colour of surface points.

    Parameters
    ----------
    base : (n, 3) float64
        Base (albedo) colour, linear RGB.
    normals : (n, 3) float64
        Surface normals (any length; normalized here).
    points_in_world : (n, 3) float64
        Surface points, metres.
    eye : (3,) float64
        Viewer position, metres.
    material : toolkit.raster.scene.Material
        ``ka, kd, ks`` (RGB), ``shininess``, ``reflection`` in ``lambert | phong | blinn``.
    lights : list of toolkit.raster.scene.Light
    ambient : (3,) float
        Ambient intensity ``Ia`` per channel.

    Returns
    -------
    (n, 3) float64
        Linear RGB, not clamped.
    """
    base = np.asarray(base, dtype=np.float64)
    p = np.asarray(points_in_world, dtype=np.float64)
    N = _unit(np.asarray(normals, dtype=np.float64))
    V = _unit(np.asarray(eye, dtype=np.float64) - p)
    N = np.where((np.sum(N * V, -1) < 0)[..., None], -N, N)
    ka, kd, ks = (np.asarray(x, dtype=np.float64) for x in (material.ka, material.kd, material.ks))
    out = ka * np.asarray(ambient, dtype=np.float64) * base
    want_spec = material.reflection != "lambert" and np.any(ks > 0)
    for light in lights:
        L, f = light_vectors(light, p)
        I = np.asarray(light.color, dtype=np.float64) * f[..., None]
        ndl = np.sum(N * L, -1)
        lit = ndl > 0
        out = out + kd * base * I * np.maximum(ndl, 0.0)[..., None]
        if want_spec:
            if material.reflection == "phong":
                R = 2.0 * ndl[..., None] * N - L
                s = np.maximum(np.sum(R * V, -1), 0.0)
            else:
                H = _unit(L + V)
                s = np.maximum(np.sum(N * H, -1), 0.0)
            spec = np.where(lit, s ** material.shininess, 0.0)
            out = out + ks * I * spec[..., None]
    return out


def bump_normal(n: np.ndarray, p_u: np.ndarray, p_v: np.ndarray, f_u: np.ndarray, f_v: np.ndarray) -> np.ndarray:
    """Blinn's bump mapping [S §3.2.3]: ``N' = N + (F_u (N x P_v) + F_v (P_u x N)) / |N|``.

    Parameters
    ----------
    n : (..., 3) float64
        Surface normal ``N = P_u x P_v`` (any length).
    p_u, p_v : (..., 3) float64
        Surface tangents ``dP/du``, ``dP/dv``.
    f_u, f_v : (...) float64
        Derivatives of the bump height ``F(u, v)``.

    Returns
    -------
    (..., 3) float64
        The perturbed normal ``N'`` (not normalized).
    """
    n = np.asarray(n, dtype=np.float64)
    ln = np.linalg.norm(n, axis=-1, keepdims=True)
    ln = np.where(ln > 0, ln, 1.0)
    return n + (np.asarray(f_u)[..., None] * np.cross(n, p_v) + np.asarray(f_v)[..., None] * np.cross(p_u, n)) / ln
