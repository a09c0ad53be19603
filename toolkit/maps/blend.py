"""Multi-projector blend weights: sum to 1 on every lit surface point, smooth toward each border.

For projector ``i`` and a surface point X, ``e_i(X)`` is
``smoothstep(dist_i(X) / ramp_i)``: ``dist_i`` is the distance (in pixels) from X's position in
i's picture to the nearest pixel that i does not light (the picture border and any coverage hole,
from a Euclidean distance transform of the hit mask), ``ramp_i = falloff * min(W_i, H_i)``; it is 0
where i does not light X. The linear-light weight is ``w_i(X) = e_i(X) / sum_k e_k(X)``, so the
weights of all projectors that light X sum to 1; ``w_i = 1`` where i is alone. The signal-space
blend a player multiplies by is ``w^(1/gamma)``.

X's position in another projector's picture is found without inverting its lens or mirror: the
nearest of that projector's baked surface points (a k-d tree), refined to sub-pixel accuracy with
the local Jacobian of its world-position pass, accepted if it is within 1.5 pixel footprints and on
the same surface. Pure numpy + scipy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toolkit.bake.mirror import row_norm
from toolkit.counters import COUNTERS
from toolkit.projection.maps import PARALLEL_ITEMS, run_together
from toolkit.raster.vec import _dot, _planes


def smoothstep(x):
    """``3x^2 - 2x^3`` on [0, 1], clamped outside.

    >>> smoothstep(np.array([-1.0, 0.5, 2.0])).tolist()
    [0.0, 0.5, 1.0]
    """
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _bilinear(img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Sample (H, W) ``img`` at continuous pixel coords (pixel centre i at i + 0.5), edge-clamped."""
    h, w = img.shape
    x = np.clip(u - 0.5, 0.0, w - 1.0)
    y = np.clip(v - 0.5, 0.0, h - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), max(w - 2, 0))
    y0 = np.minimum(np.floor(y).astype(np.int64), max(h - 2, 0))
    x1 = np.minimum(x0 + 1, w - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    fx, fy = x - x0, y - y0
    return ((1 - fx) * (1 - fy) * img[y0, x0] + fx * (1 - fy) * img[y0, x1]
            + (1 - fx) * fy * img[y1, x0] + fx * fy * img[y1, x1])


#: samples :meth:`CoverageLocator.locate` considers per point (the nearest acceptable one is used)
NEAREST_K = 8


@dataclass
class CoverageLocator:
    """Finds surface points in one projector's picture (sub-pixel), from its bake."""

    world_position: np.ndarray  # (H, W, 3)
    hit: np.ndarray             # (H, W)
    surface_id: np.ndarray      # (H, W)
    normals: np.ndarray | None = None  # (H, W, 3) lit-side normals, optional

    def __post_init__(self):
        from scipy.spatial import cKDTree

        wp = np.asarray(self.world_position, dtype=np.float64)
        self.h, self.w = self.hit.shape
        self.rows, self.cols = np.nonzero(self.hit)
        # a sliding-midpoint tree, not a median-balanced one: 3x faster to build for a 1920x1080 bake's
        # 2M samples (0.66 against 1.9 s; its queries ~10% slower), the same nearest samples
        lit = wp[self.hit]
        tree = (lambda: cKDTree(lit, balanced_tree=False, compact_nodes=False)) if self.rows.size else (lambda: None)
        # Jacobian d S / d (u, v): central differences where both neighbours are lit and agree,
        # else the shorter one-sided difference (the other side crosses a depth discontinuity);
        # a pixel with no usable neighbour along an axis gets 0 there. The tree and the two
        # Jacobian columns are independent: on threads for a large picture (0.65 -> 0.34 s at
        # 1920x1080 on 2 cores)
        threads = 3 if self.hit.size >= PARALLEL_ITEMS else 1  # one each (the OS shares the cores)
        self.tree, self.du, self.dv = run_together(tree, lambda: self._diff(wp, axis=1),
                                                   lambda: self._diff(wp, axis=0), threads=threads)
        foot = np.maximum(row_norm(self.du), row_norm(self.dv))
        self.footprint = foot
        # search radius for the k-d tree: the largest footprint, but not beyond 4x the 99.9th
        # percentile (a few pixels straddling a depth jump would make every search slow)
        if self.rows.size:
            fh = foot[self.hit]
            self.max_footprint = float(min(fh.max(), 4.0 * np.percentile(fh, 99.9)))
        else:
            self.max_footprint = 0.0

    def _diff(self, wp, axis):
        # column math (toolkit.raster.vec): the same differences and tests as row-wise norms and
        # einsums, without numpy's slow reductions over a last axis of 3 (0.25 against 0.1 s a
        # 1920x1080 bake)
        hit, sid = self.hit, self.surface_id
        a = tuple(slice(None, -1) if k == axis else slice(None) for k in range(2))
        b = tuple(slice(1, None) if k == axis else slice(None) for k in range(2))
        step = wp[b] - wp[a]  # S(next) - S(this): the forward difference of a, the backward one of b
        same = hit[a] & hit[b] & (sid[a] == sid[b])
        length = row_norm(step)  # np.linalg.norm's sum order, as the steps' lengths always were
        if self.normals is not None:
            # a step to a neighbour must run along the surface (within 30 degrees of the tangent
            # plane); a jump in depth on the same mesh (a pillar in front of a wall) must not count
            n = _planes(self.normals)
            st = _planes(step)
            okf_a = same & (np.abs(_dot(st, (n[0][a], n[1][a], n[2][a]))) <= 0.5 * length)
            okb_b = same & (np.abs(_dot(st, (n[0][b], n[1][b], n[2][b]))) <= 0.5 * length)
        else:
            okf_a = okb_b = same
        okf = np.zeros(hit.shape, dtype=bool)
        okb = np.zeros(hit.shape, dtype=bool)
        okf[a] = okf_a
        okb[b] = okb_b
        nf = np.full(hit.shape, np.inf)
        nb = np.full(hit.shape, np.inf)
        nf[a] = np.where(okf_a, length, np.inf)
        nb[b] = np.where(okb_b, length, np.inf)
        # both sides within a factor 2 of each other: a smooth surface, use the central difference
        central = okf & okb & (nf <= 2.0 * nb) & (nb <= 2.0 * nf)
        use_f = ~central & okf & (nf <= nb)
        use_b = ~central & okb & ~use_f
        # the three cases exclude each other; each is written from `step` in place (no picture-sized
        # forward / backward copies: fewer fresh pages, which two threads fault in slowly): the
        # forward difference of pixel i is step[i], the backward one step[i - 1], and the central one
        # 0.5 (step[i] + step[i - 1]) exists for the interior pixels only
        out = np.zeros_like(wp)
        np.copyto(out[a], step, where=use_f[a][..., None])
        np.copyto(out[b], step, where=use_b[b][..., None])
        inner = tuple(slice(1, -1) if k == axis else slice(None) for k in range(2))
        # interior pixel i: forward step[i] (step[b]), backward step[i - 1] (step[a])
        np.multiply(0.5, step[b] + step[a], out=out[inner], where=central[inner][..., None])
        return out

    def _pick(self, points, surface_id, normals, kk: int, bound: float):
        """The nearest acceptable lit sample among the ``kk`` nearest of each point: ``(ok, row, col,
        footprint, any)`` (ok False where none is; row, col then of the nearest or 0; ``any``: some lit
        sample lies within ``bound``)."""
        n = points.shape[0]
        dist, k = self.tree.query(points, k=kk, distance_upper_bound=bound, workers=-1)
        dist, k = dist.reshape(n, kk), k.reshape(n, kk)
        near = np.isfinite(dist) & (k < self.rows.size)
        k = np.where(near, k, 0)
        r, c = self.rows[k], self.cols[k]
        foot = self.footprint[r, c]
        cand = near & (foot > 0) & (dist <= 1.5 * foot)
        if surface_id is not None:
            cand &= self.surface_id[r, c] == surface_id[:, None]
        if normals is not None:
            cand &= np.einsum("ikj,ij->ik", self.normals[r, c], normals) > 0.9
        first = np.argmax(cand, axis=1)  # the nearest acceptable sample (candidates are sorted by distance)
        pick = np.arange(n)
        return cand[pick, first], r[pick, first], c[pick, first], foot[pick, first], near[:, 0]

    def locate(self, points: np.ndarray, surface_id: np.ndarray | None = None, normals: np.ndarray | None = None):
        """Continuous pixel coords ``(u, v)`` of ``points`` (n, 3) in this picture and a found mask.

        A point is found when a lit sample (one of the :data:`NEAREST_K` nearest) lies within 1.5 footprints, on the same surface, with a
        normal within ~25 degrees (when both have normals: a grazing pixel near a corner must not
        claim the other wall), the sub-pixel fit leaves less than half a footprint, and the fitted
        position lies in a lit pixel.
        """
        n = points.shape[0]
        u = np.zeros(n)
        v = np.zeros(n)
        found = np.zeros(n, dtype=bool)
        if self.tree is None or n == 0:
            return u, v, found
        # a bounded search: far points (not lit by this projector) end quickly with k = n. The
        # NEAREST_K nearest samples, not only the nearest: next to a corner the nearest sample may lie
        # on the other wall while samples of the point's own surface are just as close (the point was
        # then "not found", and the blend weights of a three-projector overlap summed to up to 1.27)
        bound = 1.5 * self.max_footprint if self.max_footprint > 0 else np.inf
        sid = None if surface_id is None else np.asarray(surface_id)
        nrm = normals if (normals is not None and self.normals is not None) else None
        # the nearest sample first (most points take it), then the NEAREST_K nearest for the rest:
        # the same pick as one NEAREST_K query (the nearest acceptable of them), at about half the cost
        ok, r, c, foot, near = self._pick(points, sid, nrm, 1, bound)
        again = np.flatnonzero(~ok & near)  # no sample within the bound: none of the NEAREST_K either
        kk = min(NEAREST_K, self.rows.size)
        if again.size and kk > 1:
            ok2, r2, c2, f2, _ = self._pick(points[again], None if sid is None else sid[again],
                                            None if nrm is None else nrm[again], kk, bound)
            ok[again], r[again], c[again], foot[again] = ok2, r2, c2, f2
        # one Gauss-Newton step on S(q) + J (du, dv) = X
        ju, jv = self.du[r, c], self.dv[r, c]
        rel = points - self.world_position[r, c]
        a11 = np.sum(ju * ju, -1)
        a12 = np.sum(ju * jv, -1)
        a22 = np.sum(jv * jv, -1)
        b1 = np.sum(ju * rel, -1)
        b2 = np.sum(jv * rel, -1)
        det = a11 * a22 - a12 * a12
        good = det > 1e-30
        sdet = np.where(good, det, 1.0)
        dx = np.where(good, (a22 * b1 - a12 * b2) / sdet, 0.0)
        dy = np.where(good, (a11 * b2 - a12 * b1) / sdet, 0.0)
        resid = rel - dx[:, None] * ju - dy[:, None] * jv
        ok &= np.linalg.norm(resid, axis=-1) <= 0.5 * np.maximum(foot, 1e-12)
        dx = np.clip(dx, -1.0, 1.0)
        dy = np.clip(dy, -1.0, 1.0)
        u = c + 0.5 + dx
        v = r + 0.5 + dy
        # the step is clipped to one pixel, so it can end in an unlit neighbour (the dome behind the
        # mirror, where the rays are masked as no-mirror; the far side of a lit edge): not lit there
        ri = np.clip(np.floor(v).astype(np.int64), 0, self.h - 1)
        ci = np.clip(np.floor(u).astype(np.int64), 0, self.w - 1)
        found = ok & self.hit[ri, ci]
        return np.where(found, u, 0.0), np.where(found, v, 0.0), found


class EdgeFunction:
    """``e(u, v)`` of one projector: picture-border ramps times a coverage-hole ramp.

    ``e = smoothstep(min(u, W - u) / R) * smoothstep(min(v, H - v) / R) * hole(u, v)`` with
    ``R = falloff * min(W, H)`` pixels, ``(u, v)`` continuous pixel coordinates (0 at the picture
    corner) and ``hole`` the smoothstep of the distance to the nearest unlit pixel inside the picture
    (bilinear between pixel centres). Separable border ramps keep the ratio of two projectors' ramps
    smooth where they fade out toward the same surface edge.
    """

    def __init__(self, hit: np.ndarray, falloff: float):
        self.hit = np.asarray(hit, dtype=bool)
        self.h, self.w = self.hit.shape
        self.ramp = float(falloff) * min(self.w, self.h)
        if self.ramp > 0:
            from scipy.ndimage import distance_transform_edt

            pad = np.pad(self.hit, 1, constant_values=True)  # the border is handled separately
            holes = distance_transform_edt(pad)[1:-1, 1:-1] - 0.5
            self.hole = np.where(self.hit, smoothstep(holes / self.ramp), 0.0)
        else:
            self.hole = self.hit.astype(np.float64)

    def __call__(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        inside = (u >= 0) & (u <= self.w) & (v >= 0) & (v <= self.h)
        if self.ramp > 0:
            border = smoothstep(np.minimum(u, self.w - u) / self.ramp) * smoothstep(np.minimum(v, self.h - v) / self.ramp)
        else:
            border = np.ones(np.shape(u))
        return np.where(inside, border * _bilinear(self.hole, u, v), 0.0)

    def at_pixels(self) -> np.ndarray:
        u, v = np.meshgrid(np.arange(self.w) + 0.5, np.arange(self.h) + 0.5)
        if self.ramp > 0:
            border = smoothstep(np.minimum(u, self.w - u) / self.ramp) * smoothstep(np.minimum(v, self.h - v) / self.ramp)
        else:
            border = np.ones(u.shape)
        return np.where(self.hit, np.maximum(border * self.hole, 1e-9), 0.0)


def blend_weights(bakes, *, falloff: float = 0.1, gamma: float = 2.2):
    """Blend weights of every projector.

    Parameters
    ----------
    bakes : list of objects with ``world_position (H, W, 3)``, ``hit (H, W)``, ``surface_id (H, W)``
        (``toolkit.bake.passes.ProjectorBake``), any resolutions.
    falloff : float in [0, 0.5]
        Width of the smooth ramp toward a border, as a fraction of the picture's shorter side
        (0 = hard edges).
    gamma : float
        Signal-space exponent: ``signal = weight ** (1 / gamma)``.

    Returns
    -------
    weights : list of (H, W) float64 linear weights (0 where unlit)
    signal : list of (H, W) float64 ``weights ** (1 / gamma)``
    overlap : list of (H, W) bool, pixels also lit by another projector
    """
    COUNTERS["blend"] += 1
    edges = [EdgeFunction(b.hit, falloff) for b in bakes]
    locators = [CoverageLocator(b.world_position, b.hit, b.surface_id, getattr(b, "surface_normal", None))
                for b in bakes]
    weights, signal, overlap = [], [], []
    for i, b in enumerate(bakes):
        pts = b.world_position[b.hit]
        sid = b.surface_id[b.hit]
        nrm = b.surface_normal[b.hit] if getattr(b, "surface_normal", None) is not None else None
        own = edges[i].at_pixels()[b.hit]
        total = own.copy()
        ov = np.zeros(pts.shape[0], dtype=bool)
        for j, loc in enumerate(locators):
            if j == i:
                continue
            u, v, found = loc.locate(pts, sid, nrm)
            ej = np.where(found, edges[j](u, v), 0.0)
            total += ej
            ov |= ej > 0
        wi = np.zeros(b.hit.shape)
        wi[b.hit] = own / total
        o = np.zeros(b.hit.shape, dtype=bool)
        o[b.hit] = ov
        weights.append(wi)
        signal.append(np.where(b.hit, wi ** (1.0 / gamma), 0.0))
        overlap.append(o)
    return weights, signal, overlap


def sample_weight(weights: np.ndarray, bake, points: np.ndarray, surface_id=None, normals=None):
    """Weight of a projector at surface points (bilinear in its weight map); 0 where it does not light them."""
    loc = CoverageLocator(bake.world_position, bake.hit, bake.surface_id, getattr(bake, "surface_normal", None))
    u, v, found = loc.locate(points, surface_id, normals)
    return np.where(found, _bilinear(weights, u, v), 0.0), found
