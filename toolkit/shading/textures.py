"""Texture sampling (numpy twin of GL's bilinear filter with texel centres at ``(i + 0.5) / size``).

Texture coordinates: ``u`` to the right, ``v`` upwards (OpenGL/OBJ convention); the picture's row 0
is its top, so ``v = 1`` is row 0.
"""

from __future__ import annotations

import numpy as np


def sample_bilinear(texture: np.ndarray, uv: np.ndarray, *, wrap: bool = True) -> np.ndarray:
    """Bilinear sample of ``texture (h, w[, c])`` at ``uv (n, 2)``; repeat (``wrap``) or clamp to edge.

    Returns ``(n, c)`` float64 (``(n,)`` for a 2-D texture).
    """
    tex = np.asarray(texture, dtype=np.float64)
    uv = np.asarray(uv, dtype=np.float64)
    h, w = tex.shape[:2]
    x = uv[:, 0] * w - 0.5
    y = (1.0 - uv[:, 1]) * h - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)
    fy = (y - y0)
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)

    def idx(i, n):
        return np.mod(i, n) if wrap else np.clip(i, 0, n - 1)

    xa, xb, ya, yb = idx(x0, w), idx(x0 + 1, w), idx(y0, h), idx(y0 + 1, h)
    if tex.ndim == 3:
        fx, fy = fx[:, None], fy[:, None]
    top = tex[ya, xa] * (1 - fx) + tex[ya, xb] * fx
    bot = tex[yb, xa] * (1 - fx) + tex[yb, xb] * fx
    return top * (1 - fy) + bot * fy


def texture_gradient(height: np.ndarray, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(dF/du, dF/dv)`` of a height map ``(h, w)`` at ``uv (n, 2)`` by central differences of one texel."""
    h, w = np.asarray(height).shape[:2]
    du = np.array([1.0 / w, 0.0])
    dv = np.array([0.0, 1.0 / h])
    fu = (sample_bilinear(height, uv + du) - sample_bilinear(height, uv - du)) * (w / 2.0)
    fv = (sample_bilinear(height, uv + dv) - sample_bilinear(height, uv - dv)) * (h / 2.0)
    return fu, fv
