"""Lens distortion on normalized camera coordinates: OpenCV's model and the seed's eq. (38).

Both models map undistorted normalized coordinates ``xy = (X/Z, Y/Z)`` to distorted ones with
:meth:`distort`, and back with :meth:`undistort`, a damped Newton iteration with the analytic
Jacobian converged to 1e-9 (in normalized units, usually far below). Where the inverse does not
exist or is not unique (beyond the fold of a strong barrel distortion, a pole of OpenCV's rational
denominator) the point is masked: ``valid=False`` and ``xy = 0``. Pure numpy.

OpenCV (``cv2.projectPoints``), with ``r2 = x^2 + y^2``::

    radial = (1 + k1 r2 + k2 r2^2 + k3 r2^3) / (1 + k4 r2 + k5 r2^2 + k6 r2^3)
    x' = x radial + 2 p1 x y + p2 (r2 + 2 x^2) + s1 r2 + s2 r2^2
    y' = y radial + p1 (r2 + 2 y^2) + 2 p2 x y + s3 r2 + s4 r2^2

Seed, [F] eq. (38), with ``r = f.f``::

    f' = f + (k1 r + k2 r^2 + ...) f + (p.f) f + (q1 r, q2 r)
"""

from __future__ import annotations

import numpy as np

__all__ = ["OpenCVDistortion", "SeedDistortion", "UNDISTORT_TOL"]

#: Convergence target of :meth:`undistort`: residual of ``distort(xy) - target`` in normalized units.
UNDISTORT_TOL = 1e-12
_MAX_ITER = 60


def _as_xy(xy) -> np.ndarray:
    xy = np.asanyarray(xy, dtype=np.float64)
    if xy.shape[-1:] != (2,):
        raise ValueError(f"xy must have shape (..., 2), got {xy.shape}")
    return xy


def _coeffs(values, n: int, name: str) -> np.ndarray:
    arr = np.zeros(n, dtype=np.float64)
    vals = np.asarray([] if values is None else values, dtype=np.float64).ravel()
    if vals.size > n:
        raise ValueError(f"{name}: at most {n} coefficients, got {vals.size}")
    if not np.all(np.isfinite(vals)):
        raise ValueError(f"{name}: coefficients must be finite, got {vals.tolist()}")
    arr[: vals.size] = vals
    return arr


class _Distortion:
    """Shared Newton inverse. Subclasses implement ``_eval(x, y) -> (xd, yd, J, ok)``."""

    def distort(self, xy):
        """Distort normalized coordinates.

        Parameters
        ----------
        xy : (..., 2) float64
            Undistorted normalized coordinates ``(X/Z, Y/Z)``.

        Returns
        -------
        (..., 2) float64
            Distorted normalized coordinates; ``0`` where the model is undefined (a pole of
            the rational denominator), see :meth:`distort_valid`.
        """
        out, _ = self.distort_valid(xy)
        return out

    def distort_valid(self, xy):
        """Like :meth:`distort` but also returns ``valid (...,) bool`` (False at a denominator pole)."""
        xy = _as_xy(xy)
        xd, yd, _, ok = self._eval(xy[..., 0], xy[..., 1])
        out = np.stack([np.where(ok, xd, 0.0), np.where(ok, yd, 0.0)], axis=-1)
        return out, ok

    def jacobian(self, xy):
        """``(..., 2, 2)`` float64 Jacobian ``d distort / d xy`` (rows: x', y')."""
        xy = _as_xy(xy)
        _, _, jac, ok = self._eval(xy[..., 0], xy[..., 1])
        return np.where(ok[..., None, None], jac, 0.0)

    def undistort(self, xy):
        """Invert :meth:`distort` by damped Newton iteration.

        Parameters
        ----------
        xy : (..., 2) float64
            Distorted normalized coordinates.

        Returns
        -------
        xy_u : (..., 2) float64
            Undistorted coordinates with ``distort(xy_u) = xy`` to ``UNDISTORT_TOL``; ``0`` where invalid.
        valid : (...,) bool
            False where the iteration did not converge or converged onto a folded branch
            (Jacobian determinant <= 0), i.e. where the inverse is not unique or does not exist.
        """
        target = _as_xy(xy)
        shape = target.shape[:-1]
        tx = target[..., 0].ravel().copy()
        ty = target[..., 1].ravel().copy()
        finite = np.isfinite(tx) & np.isfinite(ty)
        tx[~finite] = 0.0
        ty[~finite] = 0.0
        x, y = tx.copy(), ty.copy()
        xd, yd, jac, ok = self._eval(x, y)
        res = np.hypot(xd - tx, yd - ty)
        res[~ok] = np.inf
        active = finite & (res > UNDISTORT_TOL)
        for _ in range(_MAX_ITER):
            if not active.any():
                break
            idx = np.nonzero(active)[0]
            j = jac[idx]
            ex, ey = xd[idx] - tx[idx], yd[idx] - ty[idx]
            det = j[:, 0, 0] * j[:, 1, 1] - j[:, 0, 1] * j[:, 1, 0]
            good = np.abs(det) > 1e-300
            det = np.where(good, det, 1.0)
            dx = np.where(good, (j[:, 1, 1] * ex - j[:, 0, 1] * ey) / det, 0.0)
            dy = np.where(good, (-j[:, 1, 0] * ex + j[:, 0, 0] * ey) / det, 0.0)
            step = np.ones(idx.size)
            cur = res[idx]
            accepted = np.zeros(idx.size, dtype=bool)
            nx, ny = x[idx].copy(), y[idx].copy()
            nxd, nyd, njac = xd[idx].copy(), yd[idx].copy(), j.copy()
            nres = cur.copy()
            for _ in range(12):  # backtracking line search on the residual
                todo = ~accepted & good
                if not todo.any():
                    break
                cx = x[idx] - step * dx
                cy = y[idx] - step * dy
                cxd, cyd, cjac, cok = self._eval(cx, cy)
                cres = np.where(cok, np.hypot(cxd - tx[idx], cyd - ty[idx]), np.inf)
                take = todo & (cres < cur)
                nx[take], ny[take] = cx[take], cy[take]
                nxd[take], nyd[take], njac[take], nres[take] = cxd[take], cyd[take], cjac[take], cres[take]
                accepted |= take
                step = np.where(accepted, step, step * 0.5)
            x[idx], y[idx] = nx, ny
            xd[idx], yd[idx], jac[idx], res[idx] = nxd, nyd, njac, nres
            stalled = ~accepted
            active[idx[stalled]] = False
            active[idx] &= res[idx] > UNDISTORT_TOL
        det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
        scale = 1.0 + np.hypot(tx, ty)
        valid = finite & (res <= UNDISTORT_TOL * scale * 1e2) & (det > 0) & np.isfinite(x) & np.isfinite(y)
        out = np.stack([np.where(valid, x, 0.0), np.where(valid, y, 0.0)], axis=-1)
        return out.reshape(shape + (2,)), valid.reshape(shape)


class OpenCVDistortion(_Distortion):
    """OpenCV's distortion model (radial rational k1..k6, tangential p1, p2, thin prism s1..s4).

    Parameters
    ----------
    k : sequence of float, up to 6
        Radial coefficients k1..k6 (any prefix; missing ones are 0).
    p : sequence of float, up to 2
        Tangential coefficients p1, p2.
    s : sequence of float, up to 4
        Thin-prism coefficients s1..s4.

    Examples
    --------
    >>> d = OpenCVDistortion(k=(-0.2, 0.05), p=(1e-3, -2e-3))
    >>> xy_d = d.distort([0.3, -0.2])
    >>> xy, ok = d.undistort(xy_d)
    >>> bool(ok and abs(xy - [0.3, -0.2]).max() < 1e-12)
    True
    """

    def __init__(self, k=(), p=(), s=()):
        self.k = _coeffs(k, 6, "k")
        self.p = _coeffs(p, 2, "p")
        self.s = _coeffs(s, 4, "s")

    def opencv_coeffs(self) -> np.ndarray:
        """The 12-vector ``(k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4)`` in cv2's order."""
        k, p, s = self.k, self.p, self.s
        return np.array([k[0], k[1], p[0], p[1], k[2], k[3], k[4], k[5], s[0], s[1], s[2], s[3]])

    def _eval(self, x, y):
        k1, k2, k3, k4, k5, k6 = self.k
        p1, p2 = self.p
        s1, s2, s3, s4 = self.s
        r2 = x * x + y * y
        a = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        b = 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6))
        da = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)
        db = k4 + r2 * (2.0 * k5 + 3.0 * k6 * r2)
        ok = b > 1e-12
        bs = np.where(ok, b, 1.0)
        g = a / bs
        dg = (da * bs - a * db) / (bs * bs)  # d radial / d r2
        xd = x * g + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) + s1 * r2 + s2 * r2 * r2
        yd = y * g + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y + s3 * r2 + s4 * r2 * r2
        jac = np.empty(np.shape(x) + (2, 2))
        jac[..., 0, 0] = g + 2.0 * x * x * dg + 2.0 * p1 * y + 6.0 * p2 * x + 2.0 * s1 * x + 4.0 * s2 * r2 * x
        jac[..., 0, 1] = 2.0 * x * y * dg + 2.0 * p1 * x + 2.0 * p2 * y + 2.0 * s1 * y + 4.0 * s2 * r2 * y
        jac[..., 1, 0] = 2.0 * x * y * dg + 2.0 * p1 * x + 2.0 * p2 * y + 2.0 * s3 * x + 4.0 * s4 * r2 * x
        jac[..., 1, 1] = g + 2.0 * y * y * dg + 6.0 * p1 * y + 2.0 * p2 * x + 2.0 * s3 * y + 4.0 * s4 * r2 * y
        ok = ok & np.isfinite(xd) & np.isfinite(yd)
        return xd, yd, jac, ok

    def __repr__(self):
        return f"OpenCVDistortion(k={self.k.tolist()}, p={self.p.tolist()}, s={self.s.tolist()})"


class SeedDistortion(_Distortion):
    """The seed's lens distortion, [F] eq. (38): radial ``k``, thin prism ``p``, decentering ``q``.

    ``f' = f + (k1 r + k2 r^2 + ...) f + (p . f) f + (q1 r, q2 r)`` with ``r = f . f``.
    This is *not* OpenCV's parameterization (see :class:`OpenCVDistortion`).

    Parameters
    ----------
    k : sequence of float
        Radial coefficients k1, k2, ... (any number).
    p : (2,) float
        ``(px, py)``.
    q : (2,) float
        ``(q1, q2)``.

    Examples
    --------
    >>> d = SeedDistortion(k=(0.1,), p=(0.01, 0.0), q=(0.0, 0.02))
    >>> d.distort([[1.0, 0.0]]).round(6).tolist()
    [[1.11, 0.02]]
    """

    def __init__(self, k=(), p=(), q=()):
        kk = np.asarray(k, dtype=np.float64).ravel()
        if not np.all(np.isfinite(kk)):
            raise ValueError(f"k: coefficients must be finite, got {kk.tolist()}")
        self.k = kk
        self.p = _coeffs(p, 2, "p")
        self.q = _coeffs(q, 2, "q")

    def _eval(self, x, y):
        r = x * x + y * y
        poly = np.zeros_like(r)
        dpoly = np.zeros_like(r)
        for i, ki in enumerate(self.k[::-1]):  # Horner on r * (k1 + k2 r + ...)
            n = self.k.size - i  # power of r for this coefficient
            poly = poly * r + ki
            dpoly = dpoly * r + n * ki
        poly = poly * r  # sum k_n r^n
        # dpoly now holds sum n k_n r^(n-1)
        px, py = self.p
        q1, q2 = self.q
        pf = px * x + py * y
        g = 1.0 + poly + pf
        xd = x * g + q1 * r
        yd = y * g + q2 * r
        jac = np.empty(np.shape(x) + (2, 2))
        jac[..., 0, 0] = g + x * (2.0 * x * dpoly + px) + 2.0 * q1 * x
        jac[..., 0, 1] = x * (2.0 * y * dpoly + py) + 2.0 * q1 * y
        jac[..., 1, 0] = y * (2.0 * x * dpoly + px) + 2.0 * q2 * x
        jac[..., 1, 1] = g + y * (2.0 * y * dpoly + py) + 2.0 * q2 * y
        ok = np.isfinite(xd) & np.isfinite(yd)
        return xd, yd, jac, ok

    def __repr__(self):
        return f"SeedDistortion(k={self.k.tolist()}, p={self.p.tolist()}, q={self.q.tolist()})"
