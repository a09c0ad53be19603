"""Vector helpers of the triangle setup (:mod:`toolkit.raster.primitives`), float64 throughout.

Two layouts:

- rows: ``(n, 3)`` arrays (:func:`_cross`, :func:`_norm`, :func:`_unit`), used by the line and
  particle setup (:mod:`toolkit.raster.sprites`) and the per-face normals;
- column triples: ``(x, y, z)`` tuples of ``(n,)`` float64 columns (:func:`_dot`, :func:`_ccross`,
  :func:`_cunit`, ...), the per-triangle setup's layout, with the miter cap [F (4)-(5)]
  (:func:`miter_cap`) and the eye-to-triangle distance (:func:`eye_distance_to_triangle`) on top.

Every column expression keeps the operation order of the row-wise ``np.cross``/``np.einsum``
formulation it replaced, so that the results are bit-identical to it.
"""

from __future__ import annotations

import numpy as np


def _cross(a, b):
    """Row-wise cross product of ``(n, 3)`` arrays (faster than ``np.cross``; ``_cross(b, a)`` is
    exactly ``-_cross(a, b)`` since each component is one difference of two products)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty(a.shape, dtype=np.result_type(a, b))
    out[:, 0] = a1 * b2 - a2 * b1
    out[:, 1] = a2 * b0 - a0 * b2
    out[:, 2] = a0 * b1 - a1 * b0
    return out


def _norm(v):
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def _unit(v):
    n = _norm(v)
    return v / np.where(n > 0, n, 1.0)[..., None], n


# --- column math ------------------------------------------------------------------------------------
# The per-triangle setup works on ``(x, y, z)`` triples of ``(n,)`` float64 columns (views of gathered
# table rows, or contiguous): numpy's reductions and np.cross over a last axis of length 3 are several
# times slower than the same arithmetic on whole columns. Every expression keeps the operation order of
# the row-wise formulation it replaced, so that the results are bit-identical to it.


def _planes(a):
    """``(x, y, z)`` views of an ``(..., 3)`` array, as float64, for any leading shape (a picture's
    planes; the column functions below work elementwise; :func:`_columns` copies ``(n, 3)`` rows)."""
    a = np.asarray(a, dtype=np.float64)
    return a[..., 0], a[..., 1], a[..., 2]


def _dot(a, b):
    """``a . b`` of column triples, summed as ``np.einsum`` sums a last axis of 3: ``(x + z) + y``."""
    r = a[0] * b[0]
    t = a[2] * b[2]
    r += t
    r += np.multiply(a[1], b[1], out=t)
    return r


def _length(a):
    return np.sqrt(_dot(a, a))


def _ccross(a, b):
    """``a x b`` of column triples (the component formulas of ``np.cross`` and :func:`_cross`)."""
    x, y, z = a[1] * b[2], a[2] * b[0], a[0] * b[1]
    t = a[2] * b[1]
    x -= t
    y -= np.multiply(a[0], b[2], out=t)
    z -= np.multiply(a[1], b[0], out=t)
    return x, y, z


def _cunit(a, out_hat=None, out_len=None):
    """``(a / |a|, |a|)`` of a column triple (a zero vector stays zero); written into the (strided)
    views ``out_hat (x, y, z)`` and ``out_len`` when given."""
    n = _length(a)
    s = np.where(n > 0, n, 1.0)
    if out_hat is None:
        return (a[0] / s, a[1] / s, a[2] / s), n
    for k in range(3):
        np.divide(a[k], s, out=out_hat[k])
    if out_len is not None:
        out_len[...] = n
    return out_hat, n


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _columns(v: np.ndarray) -> tuple:
    """``(n, 3)`` -> ``(x, y, z)`` contiguous ``(n,)`` columns."""
    return tuple(np.ascontiguousarray(v[:, k], dtype=np.float64) for k in range(3))




def miter_cap(a_hat: tuple, b_hat: tuple, c_hat: tuple, cap: np.ndarray | None = None):
    """Smallest enclosing circle of three unit vectors [F (4)-(5)], on column triples ``(x, y, z)``.

    Returns ``S`` (the centre; ``|S|`` is the cosine of the cap's angular radius), ``S^``, ``|S|
    (n,)`` and ``ok (n,)`` (False for collinear points, ``O_s + O_t + O_p <= 0``); ``cap (n, 4)``:
    ``(S^, |S|)`` are written there.
    """
    def sq(p, q):  # |p - q|^2, summed in order (np.sum over a last axis of 3)
        r = p[0] - q[0]
        r *= r
        t = p[1] - q[1]
        t *= t
        r += t
        np.subtract(p[2], q[2], out=t)
        t *= t
        r += t
        return r

    a, b, c = sq(b_hat, c_hat), sq(c_hat, a_hat), sq(a_hat, b_hat)
    os_, ot, op = b + c, c + a, a + b
    os_ -= a
    os_ *= a
    ot -= b
    ot *= b
    op -= c
    op *= c
    tot = os_ + ot
    tot += op
    ok = tot > 1e-300
    safe = np.where(ok, tot, 1.0)
    S = []
    for k in range(3):
        v = os_ * a_hat[k]
        v += np.multiply(ot, b_hat[k], out=tot)
        v += np.multiply(op, c_hat[k], out=tot)
        v /= safe
        S.append(v)
    # an obtuse corner: the circle on the opposite side as diameter
    for w, p, q in ((os_, b_hat, c_hat), (ot, c_hat, a_hat), (op, a_hat, b_hat)):
        m = w <= 0
        if m.any():
            S = [np.where(m, 0.5 * (p[k] + q[k]), S[k]) for k in range(3)]
    if cap is None:
        s_hat, s_len = _cunit(S)
    else:
        s_hat, s_len = _cunit(S, (cap[:, 0], cap[:, 1], cap[:, 2]), cap[:, 3])
    ok &= s_len > 0
    return tuple(S), s_hat, s_len, ok


def _segment_distance2(P: tuple, d: tuple) -> np.ndarray:
    """Squared distance from the origin to the segment ``P + s d``, ``0 <= s <= 1``."""
    dd = _dot(d, d)
    s = _dot(P, d)
    np.negative(s, out=s)
    s /= np.where(dd > 0, dd, 1.0)
    np.clip(s, 0.0, 1.0, out=s)
    X = []
    for k in range(3):
        x = s * d[k]
        X.append(np.add(P[k], x, out=x))
    return _dot(X, X)


def _eye_distance(A: tuple, B: tuple, C: tuple, plane_distance: np.ndarray) -> np.ndarray:
    """:func:`eye_distance_to_triangle` on column triples."""
    AB, AC = _sub(B, A), _sub(C, A)
    N = _ccross(AB, AC)
    nn = _dot(N, N)
    nn_safe = np.where(nn > 0, nn, 1.0)
    # foot of the perpendicular from the origin, in barycentrics (u on AB, v on AC)
    t = _dot(A, N)
    t /= nn_safe
    F = []
    for k in range(3):
        f = t * N[k]
        F.append(np.subtract(f, A[k], out=f))  # foot minus A
    u = _dot(_ccross(F, AC), N)
    u /= nn_safe
    v = _dot(_ccross(AB, F), N)
    v /= nn_safe
    inside = u >= 0
    inside &= v >= 0
    inside &= nn > 0
    u += v
    inside &= u <= 1
    # the nearest edge point; sqrt is monotonic: the square root of the least squared distance is the
    # least distance, bit for bit
    edge = _segment_distance2(A, AB)  # B - A
    np.minimum(edge, _segment_distance2(B, _sub(C, B)), out=edge)
    np.minimum(edge, _segment_distance2(C, _sub(A, C)), out=edge)
    np.sqrt(edge, out=edge)
    return np.where(inside, np.abs(plane_distance), edge)


def eye_distance_to_triangle(A, B, C, plane_distance=None) -> np.ndarray:
    """Distance from the origin (the eye) to the nearest point of each triangle ``A, B, C (n, 3)``.

    The foot of the perpendicular when it falls inside the triangle, else the nearest edge point.
    ``plane_distance (n,)``: the distance to the triangle's plane, when the caller has it.
    """
    A, B, C = (_columns(np.asarray(x, dtype=np.float64).reshape(-1, 3)) for x in (A, B, C))
    if plane_distance is None:
        N = _ccross(_sub(B, A), _sub(C, A))
        nn = _dot(N, N)
        plane_distance = np.abs(_dot(A, N)) / np.sqrt(np.where(nn > 0, nn, 1.0))
    return _eye_distance(A, B, C, plane_distance)
