"""Line and particle setup of :func:`toolkit.raster.primitives.build_primitives` [F (16), (18)].

One :class:`~toolkit.raster.primitives.Primitives` row per segment (``kind`` LINE: ``cap`` the
midpoint direction, ``n[:, 0]`` the plane normal ``(A x B)^``, ``pos[:, :2]`` the eye-relative ends,
``width`` pixels) or per particle sprite (``kind`` PARTICLE: ``cap`` the bounding cone ``(P^, cos)``,
``pos[:, 0]`` the eye-relative centre, ``radius``, ``n[:, :2]`` the sprite axes), float64, already in
key order (the midpoint distance; the nearest distance ``max(|P| - radius, 0)``) so that
:func:`~toolkit.raster.primitives.build_primitives` needs no permutation.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from toolkit.raster.primitives import FLAG_NORMAL, FLAG_TEXTURE, LINE, PARTICLE, Primitives, _empty
from toolkit.raster.vec import _unit


def _permutation(key) -> np.ndarray | None:
    """The stable sort order of ``key``, or None where ``key`` is in that order already."""
    order = np.argsort(key, kind="stable")
    return order if np.any(order[1:] < order[:-1]) else None


def _setup_lines(lines, eye, sort: bool = True) -> Primitives:
    # in key order (the distance of the midpoint, stable), so that build_primitives needs no permutation;
    # ``sort`` False: in the segments' order (the depth mode, whose result does not depend on it)
    if sort:
        seg = lines.segments - eye
        order = _permutation(np.linalg.norm(0.5 * (seg[:, 0] + seg[:, 1]), axis=-1))
        if order is not None:
            lines = dataclasses.replace(lines, segments=lines.segments[order], colors=lines.colors[order])
    A = lines.segments[:, 0] - eye
    B = lines.segments[:, 1] - eye
    n, ln = _unit(np.cross(A, B))
    a_hat, la = _unit(A)
    b_hat, lb = _unit(B)
    L = 0.5 * (a_hat + b_hat)
    l_hat, l_len = _unit(L)
    keep = (ln > 0) & (la > 0) & (lb > 0) & (l_len > 0)
    if not keep.all():  # a degenerate segment (through the eye, zero length) is not drawn
        A, B, n, ln, la, lb, l_hat, l_len = A[keep], B[keep], n[keep], ln[keep], la[keep], lb[keep], l_hat[keep], l_len[keep]
        colors = lines.colors[keep]
    else:
        colors = lines.colors
    P = len(A)
    # the fields a line does not use and the constant ones as broadcast views, as _setup_particles
    cap = np.empty((P, 4))
    cap[:, :3], cap[:, 3] = l_hat, l_len
    nn = np.zeros((P, 3, 3))
    nn[:, 0] = n
    elen = np.zeros((P, 3))
    elen[:, 0] = ln
    pos = np.zeros((P, 3, 3))
    pos[:, 0], pos[:, 1] = A, B
    row = _empty(P, lazy=True, cap=cap, n=nn, elen=elen, pos=pos,
                 rmin=ln / np.linalg.norm(B - A, axis=-1), rmax=np.maximum(la, lb),
                 width=np.broadcast_to(float(lines.width_px), (P,)), kind=np.broadcast_to(np.int64(LINE), (P,)),
                 color=np.broadcast_to(colors[:, None], (P, 3, 3)), key=np.linalg.norm(0.5 * (A + B), axis=-1))
    return Primitives(**row)


def _setup_particles(parts, eye, mat, sort: bool = True) -> Primitives:
    # in key order (the nearest distance max(|P| - radius, 0), stable), as _setup_lines (``sort`` False:
    # in the particles' order). The fields a particle does not use, and those equal for all of them,
    # are read-only broadcast views (a 50k-star field's frame allocated and filled ~14 MB of float64
    # zeros before): what reads them (the GL packing, the numpy reference) reads them as arrays; a join
    # or a take makes them real
    Pc = parts.centers - eye
    rad, colors = parts.radii, parts.colors
    order = _permutation(np.maximum(np.linalg.norm(Pc, axis=-1) - rad, 0.0)) if sort else None
    if order is not None:
        # the centres' rows permuted: (centres - eye)[order] is centres[order] - eye, value for value
        Pc, rad, colors = Pc[order], rad[order], colors[order]
    p_hat, lp = _unit(Pc)
    keep = rad > 0
    inside = rad * rad >= lp * lp
    cos = np.where(inside, -1.0, np.sqrt(np.clip(1.0 - rad * rad / np.where(lp > 0, lp * lp, 1.0), 0.0, 1.0)))
    p_hat = np.where((lp > 0)[:, None], p_hat, np.array([1.0, 0.0, 0.0]))
    if not keep.all():  # a zero radius is not drawn
        Pc, rad, colors, p_hat, lp, cos = Pc[keep], rad[keep], colors[keep], p_hat[keep], lp[keep], cos[keep]
    P = len(rad)
    cap = np.empty((P, 4))
    cap[:, :3], cap[:, 3] = p_hat, cos
    pos = np.zeros((P, 3, 3))
    pos[:, 0] = Pc
    # sprite axes [F (18)] for +Z up: X^ horizontal and perpendicular to P^, Y^ = X^ x P^
    xh = np.stack([p_hat[:, 1], -p_hat[:, 0], np.zeros(P)], axis=1)
    xh, lx = _unit(xh)
    xh = np.where((lx > 1e-12)[:, None], xh, np.array([1.0, 0.0, 0.0]))
    n = np.zeros((P, 3, 3))
    n[:, 0], n[:, 1] = xh, np.cross(xh, p_hat)
    rmin = np.maximum(lp - rad, 0.0)
    flags = (FLAG_NORMAL if mat.shading == "phong" else 0) | (FLAG_TEXTURE if mat.texture is not None else 0)
    const = {"kind": np.int64(PARTICLE), "material": np.int64(parts.material), "flags": np.int64(flags)}
    row = _empty(P, lazy=True, cap=cap, pos=pos, n=n, radius=rad, rmin=rmin, rmax=lp + rad, key=rmin.copy(),
                 color=np.broadcast_to((colors * np.asarray(mat.color))[:, None], (P, 3, 3)),
                 **{k: np.broadcast_to(v, (P,)) for k, v in const.items()})
    return Primitives(**row)
