"""Tile bounding cones of a perspective map and the cone-against-cap overlap test.

Per tile of ``tile x tile`` pixels (computed once per map): the axis ``normalize(sum of the tile's
valid directions)``, the half-angle ``max angle(axis, G)`` and the tile's largest pixel angle (the
margin for the steps' ramps). A tile without valid pixels gets half-angle -1 (never overlaps); a
tile whose directions spread over more than a hemisphere gets pi (always overlaps). Works for every
map kind, analytic or baked, since it only reads the directions.

GLSL twin: ``shaders/raster/binning.glsl``. The coarse level is binned here in numpy (ordered lists);
the finer levels on the GPU (``bin_refine.comp``), the finest with the edge tests whose twins are
:func:`cone_edge_overlap`, :func:`corner_edge_overlap` and :func:`tile_plane_apart`.
"""

from __future__ import annotations

import numpy as np


MARGIN_PX = 3.5  # ramp margin around a cap, in pixels (pstep's half pixel and the no-miter guard of 3)
MARGIN_MITER_PX = 1.5  # with the miter test every mask ends half a pixel outside the cap
#: the miter margin of a frame of triangles only: a triangle's mask ends half a ramp outside its ramped
#: edges, gpstep's ramp 1/delta = sqrt((|dG/dx|^2 + |dG/dy|^2) / 2) <= the tile's largest pixel angle p,
#: pstep's |grad g| <= sqrt(2) p (equal only on a fully sheared pixel frame): half a ramp <= 0.71 p.
#: Not for lines and particles: a particle's cap test, scaled by 1 / sin(cap radius), has a ramp up to
#: twice as wide on a cap smaller than a pixel (a particle lost 0.012 of a pixel at 0.75 on the sheared
#: map of test_binning_loses_nothing_on_a_sheared_map), and a line's profile reaches its half width more.
#: 1.5 against 0.75: the soup's fine lists 23% (fisheye) and 31% (mirror dome) longer; 0.5 loses
#: fragments (test_a_seam_and_the_map_border_lose_no_fragment)
MARGIN_TIGHT_PX = 0.75
#: the sets of binning cones by margin (the keys of a level's cone buffers in the rasterizer): True the miter
#: test's (MARGIN_MITER_PX), False without it (MARGIN_PX), "tight" the miter test's for frames of
#: triangles only (MARGIN_TIGHT_PX)
CONE_SETS = (True, False, "tight")


def tile_cones(dirs: np.ndarray, valid: np.ndarray, tile: int, dgx: np.ndarray, dgy: np.ndarray,
               margin_px: float = MARGIN_PX) -> np.ndarray:
    """Bounding cones of the map's tiles, widened by ``margin_px`` of the tile's largest pixel angle.

    Parameters
    ----------
    dirs : (H, W, 3) float64
    valid : (H, W) bool
    tile : int
        Tile size in pixels.
    dgx, dgy : (H, W, 3) float64
        Map derivatives (:func:`toolkit.raster.steps.map_derivatives`).

    Returns
    -------
    (ty, tx, 2, 4) float64
        ``[..., 0] = (axis, half_angle_rad)`` (-1: no valid pixel; pi: spread over a hemisphere),
        ``[..., 1] = (cos, sin of the half-angle, max pixel angle, half-angle before the margin)``
        (the last: what :func:`merge_cones` starts from; -1 empty, pi spread); ``ty = ceil(H / tile)``,
        ``tx = ceil(W / tile)``.
    """
    H, W = valid.shape
    ty, tx = -(-H // tile), -(-W // tile)
    ph, pw = ty * tile - H, tx * tile - W
    g = np.pad(np.asarray(dirs, dtype=np.float64), ((0, ph), (0, pw), (0, 0)))
    v = np.pad(np.asarray(valid, dtype=bool), ((0, ph), (0, pw)))
    pa = np.sqrt(np.maximum(np.sum(dgx ** 2, -1), np.sum(dgy ** 2, -1)))
    pa = np.pad(pa, ((0, ph), (0, pw)))
    g = g.reshape(ty, tile, tx, tile, 3).transpose(0, 2, 1, 3, 4).reshape(ty, tx, tile * tile, 3)
    v = v.reshape(ty, tile, tx, tile).transpose(0, 2, 1, 3).reshape(ty, tx, tile * tile)
    pa = pa.reshape(ty, tile, tx, tile).transpose(0, 2, 1, 3).reshape(ty, tx, tile * tile)
    s = (g * v[..., None]).sum(axis=2)
    ls = np.linalg.norm(s, axis=-1)
    cnt = v.sum(axis=2)
    axis = s / np.where(ls > 0, ls, 1.0)[..., None]
    cosang = np.where(v, np.einsum("abkc,abc->abk", g, axis), 1.0)
    pmax = np.where(v, pa, 0.0).max(axis=2)
    raw = np.arccos(np.clip(cosang.min(axis=2), -1.0, 1.0)) + 1e-6
    return _cone_records(axis, raw, pmax, cnt == 0, ls <= 1e-6 * np.maximum(cnt, 1), margin_px)


def _cone_records(axis, raw, pmax, empty, spread, margin_px) -> np.ndarray:
    """The ``(..., 2, 4)`` records of :func:`tile_cones` from the axes, the half-angles before the
    margin and the largest pixel angles (the layout ``tile_cones.comp`` writes)."""
    ang = raw + margin_px * pmax
    ang = np.where(spread | (ang >= np.pi / 2), np.pi, ang)
    ang = np.where(empty, -1.0, ang)
    out = np.zeros(axis.shape[:-1] + (2, 4))
    out[..., 0, :3] = axis
    out[..., 0, 3] = ang
    out[..., 1, 0] = np.cos(np.clip(ang, 0.0, np.pi))
    out[..., 1, 1] = np.sin(np.clip(ang, 0.0, np.pi))
    out[..., 1, 2] = pmax
    out[..., 1, 3] = np.where(empty, -1.0, np.where(spread, np.pi, raw))
    return out


def merge_cones(below: np.ndarray, coarse: int, margin_px: float = MARGIN_PX) -> np.ndarray:
    """The next coarser level's cones ``(ceil(ty / coarse), ceil(tx / coarse), 2, 4)`` from ``below``
    ``(ty, tx, 2, 4)`` (:func:`tile_cones` or a merge), O(tiles): the float64 twin of
    ``tile_cones.comp`` (MERGE).

    Axis: ``normalize(sum of the lit children's axes)``; half-angle before the margin: the largest
    ``angle(axis, child axis) + child's`` (+ 1e-5): every direction a child cone holds lies in it (the
    triangle inequality on the sphere), so the tile's own pixels do; the largest pixel angle is the
    children's. A spread child, or children whose axes cancel, spread the tile.
    """
    b = np.asarray(below, dtype=np.float64)
    ty, tx = b.shape[:2]
    py, px = -(-ty // coarse), -(-tx // coarse)
    pad = np.zeros((py * coarse, px * coarse, 2, 4))
    pad[..., 1, 3] = -1.0  # padding children: empty
    pad[:ty, :tx] = b
    c = pad.reshape(py, coarse, px, coarse, 2, 4).transpose(0, 2, 1, 3, 4, 5).reshape(py, px, coarse * coarse, 2, 4)
    raw_c = c[..., 1, 3]
    lit = raw_c >= 0.0
    axes = c[..., 0, :3] * lit[..., None]
    s = axes.sum(axis=2)
    ls = np.linalg.norm(s, axis=-1)
    cnt = lit.sum(axis=2)
    axis = s / np.where(ls > 0, ls, 1.0)[..., None]
    spread = (lit & (raw_c >= np.pi - 1e-6)).any(axis=2) | (ls <= 1e-6 * np.maximum(cnt, 1))
    cosd = np.clip(np.einsum("abkc,abc->abk", c[..., 0, :3], axis), -1.0, 1.0)
    raw = np.where(lit, np.arccos(cosd) + raw_c, 0.0).max(axis=2) + 1e-5  # the shader's slack, as it adds it
    spread |= raw >= np.pi - 1e-6
    pmax = np.where(lit, c[..., 1, 2], 0.0).max(axis=2)
    return _cone_records(axis, raw, pmax, cnt == 0, spread, margin_px)


def prim_bins(prims, pixel_angle: float) -> np.ndarray:
    """Binning records ``(P, 4)``: ``(cos b, sin b, b, 0)`` with ``b`` the cap angle widened by half a
    line width of ``pixel_angle`` (the map's largest pixel angle)."""
    out = np.zeros((len(prims), 4))
    b = np.arccos(np.clip(prims.cap[:, 3], -1.0, 1.0)) + 0.5 * prims.width * pixel_angle
    np.minimum(b, np.pi, out=b)
    np.cos(b, out=out[:, 0])
    np.sin(b, out=out[:, 1])
    out[:, 2] = b
    return out


def cone_cap_overlap(cones: np.ndarray, cap_axes: np.ndarray, bins: np.ndarray) -> np.ndarray:
    """Can a primitive's cap meet a tile's cone? numpy twin of ``vs_cone_cap_overlap``.

    ``cones (T, 2, 4)`` from :func:`tile_cones`, ``cap_axes (P, 3)``, ``bins (P, 4)`` from
    :func:`prim_bins` -> ``(T, P)`` bool.
    """
    g = cones[:, 0, 3][:, None]
    thr = cones[:, 1, 0][:, None] * bins[None, :, 0] - cones[:, 1, 1][:, None] * bins[None, :, 1]
    d = cones[:, 0, :3] @ cap_axes.T
    ok = (g + bins[None, :, 2] >= np.pi) | (d >= thr - 1e-6)
    return ok & (g >= 0)


#: multiply-adds per block of the coarse test's float32 products: OpenBLAS runs a product of at most
#: 4 x 65536 of them on the calling thread; a larger one wakes its worker threads, which on a loaded
#: 2-core machine wait for a core (10-15 ms per product measured, against 1 ms for the whole test)
BLOCK_MNK = 1 << 18
BLOCK_TILES = 64


def coarse_lists(cones: np.ndarray, cap_axes: np.ndarray, bins: np.ndarray, threads: int = 1):
    """Ordered per-tile primitive lists: ``(offsets (T + 1,) int32, indices (N,) int32)``; tile ``t``
    holds ``indices[offsets[t]:offsets[t + 1]]`` in increasing primitive order.

    The test, per (tile, primitive) pair in float32 with a conservative slack (1e-5 on the cosine):
    ``d - cos g cos b + sin g sin b >= -1e-5`` (``d = axis . cap axis``, float32 matrix products) or
    ``g + b >= pi``, for tiles with ``g >= 0``. Per tile, a prefilter drops the primitives that
    provably fail it (:func:`_lower_bounds`) and the float32 test runs on the others only, so that the
    lists are exactly those of the test on every pair.

    The pairs go in blocks of tiles x primitives (:data:`BLOCK_MNK`), on ``threads`` worker threads (as
    in :func:`toolkit.projection.maps.run_chunks`; one by default: two were slower on the 2-core VM,
    7-8 against 6 ms at 47k primitives). The products do not depend on the blocks (checked
    bit for bit with OpenBLAS) except that a block of a single row or column goes through a matrix-
    vector product, which rounds differently: no block has one unless the whole set has.
    """
    from toolkit.projection.maps import run_chunks

    T, P = len(cones), len(cap_axes)
    if P == 0 or T == 0:
        return np.zeros(T + 1, np.int32), np.zeros(0, np.int32)
    ax = np.ascontiguousarray(cap_axes, dtype=np.float32)
    cb, sb, ab = (np.ascontiguousarray(bins[:, k], dtype=np.float32) for k in range(3))
    g = cones[:, 0, 3].astype(np.float32)
    cg, sg = cones[:, 1, 0].astype(np.float32), cones[:, 1, 1].astype(np.float32)
    axes = cones[:, 0, :3].astype(np.float32)
    pi = np.float32(np.pi)
    # per tile: the prefilter's bound; +inf for a tile without valid pixels (g < 0 or NaN: no pair
    # passes); "full" for a tile where a pair may pass by g + b >= pi (or a bound is not finite): its
    # whole row goes to the float32 test
    lower = _lower_bounds(axes, cg, sg, ax, cb, sb)
    live = g >= 0
    full = live & ~((g + ab.max() < pi) & np.isfinite(lower))
    lower = np.where(live, lower, np.inf)
    lower32 = lower.astype(np.float32)
    lower32 = np.where(lower32 > lower, np.nextafter(lower32, np.float32(-np.inf)), lower32)  # round down
    tile_blocks = _blocks(T, BLOCK_TILES)
    prim_size = max(2, BLOCK_MNK // (3 * max(t1 - t0 for t0, t1 in tile_blocks)))
    blocks = [(tb, pb) for tb in tile_blocks for pb in _blocks(P, prim_size)]
    found = [None] * len(blocks)

    def test(i0, i1):
        for i in range(i0, i1):
            (t0, t1), (p0, p1) = blocks[i]
            d = axes[t0:t1] @ ax[p0:p1].T
            cand = d >= lower32[t0:t1, None]
            cand[full[t0:t1]] = True
            flat = np.flatnonzero(cand)  # by tile, then by primitive
            t, p = np.divmod(flat, p1 - p0)
            t += t0
            p += p0
            # the float32 test on the candidates: the expressions (and roundings) of the test on every pair
            r = d.reshape(-1)[flat] - cg[t] * cb[p]
            r += sg[t] * sb[p]
            ok = (r >= -1e-5) | (g[t] + ab[p] >= pi)
            found[i] = (t[ok], p[ok])

    run_chunks(len(blocks), -(-len(blocks) // 2), test, threads=threads)
    tiles = np.concatenate([f[0] for f in found])
    prims = np.concatenate([f[1] for f in found]).astype(np.int32)
    # blocks of one tile range come primitive block by primitive block: a stable sort by tile puts
    # every tile's primitives in increasing order
    order = np.argsort(tiles.astype(np.int16 if T < 1 << 15 else np.int64), kind="stable")
    offsets = np.zeros(T + 1, np.int32)
    offsets[1:] = np.cumsum(np.bincount(tiles, minlength=T))
    return offsets, prims[order]


def _blocks(n: int, size: int) -> list[tuple[int, int]]:
    """``[i0, i1)`` blocks of ``size`` covering ``range(n)``; a last block of one is merged into the one
    before it."""
    starts = list(range(0, n, size))
    if len(starts) > 1 and n - starts[-1] == 1:
        starts.pop()
    return [(i0, starts[k + 1] if k + 1 < len(starts) else n) for k, i0 in enumerate(starts)]


def _lower_bounds(axes, cg, sg, ax, cb, sb) -> np.ndarray:
    """Per tile ``(T,) float64``: a value below which a row's axis dot product ``d`` fails the float32
    test ``fl(fl(d - fl(cos g cos b)) + fl(sin g sin b)) >= -1e-5`` for every primitive.

    ``cos g cos b - sin g sin b`` is bounded below over the primitives by the extremes of ``cos b`` and
    ``sin b`` (interval products, exact in float64 for float32 factors); the test's four float32
    roundings move the sum by at most ``2^-24`` of the magnitudes each (``<= 4.2e-7`` for unit
    vectors), far inside the extra ``1e-6 (1 + D)`` (``D`` bounds every magnitude involved).
    """
    cg, sg = cg.astype(np.float64), sg.astype(np.float64)
    cb_lo, cb_hi = float(cb.min()), float(cb.max())
    sb_lo, sb_hi = float(sb.min()), float(sb.max())
    lo = np.minimum(cg * cb_lo, cg * cb_hi) - np.maximum(sg * sb_lo, sg * sb_hi)
    ax_len = np.sqrt(3.0) * float(np.abs(ax).max())  # bounds every |cap axis|
    D = (np.linalg.norm(axes.astype(np.float64), axis=1) * ax_len + np.abs(cg) * max(abs(cb_lo), abs(cb_hi))
         + np.abs(sg) * max(abs(sb_lo), abs(sb_hi)))
    return lo - 1e-5 - 1e-6 * (1.0 + D)


def tile_corners(dirs: np.ndarray, valid: np.ndarray, tile: int) -> np.ndarray:
    """The corner bound of every ``tile x tile`` tile (numpy twin of ``tile_corners.comp``).

    Per tile of ``w x h`` pixels: the directions ``c00, c10, c01, c11`` of its corner pixels and ``eps``,
    the largest ``|G - B|`` over its valid pixels with ``B`` the bilinear mix of the corners at the
    pixel's place (``u = i / (w - 1)``, ``v = j / (h - 1)``), plus 2e-6. For every unit ``n``:
    ``G . n <= max_k c_k . n + eps`` (``B . n`` is a convex combination of the ``c_k . n``). ``eps = 8``
    (no bound) where a corner pixel is invalid. Then the tile's four edge planes through the origin,
    ``m = normalize(c_a x c_b)`` for the corner pairs (00, 10), (10, 11), (11, 01), (01, 00), oriented
    towards the other corners, with ``L = min_k c_k . m - eps``: every pixel has ``G . m >= L``; ``L = -2``
    (no bound) for a degenerate edge or without a corner bound. Returns ``(T, 8, 4)``: ``(c00, eps),
    (c10, 0), (c01, 0), (c11, 0)``, then ``(m, L)`` of the four edges, tiles row by row.
    """
    H, W = valid.shape
    d = np.where(valid[..., None], np.asarray(dirs, dtype=np.float64), 0.0)
    ty, tx = -(-H // tile), -(-W // tile)
    out = np.zeros((ty * tx, 8, 4))
    for t in range(ty * tx):
        y0, x0 = (t // tx) * tile, (t % tx) * tile
        h, w = min(tile, H - y0), min(tile, W - x0)
        g, v = d[y0:y0 + h, x0:x0 + w], valid[y0:y0 + h, x0:x0 + w]
        c = np.stack([g[0, 0], g[0, -1], g[-1, 0], g[-1, -1]])
        out[t, :4, :3] = c
        out[t, 4:, 3] = -2.0
        if not (v[0, 0] and v[0, -1] and v[-1, 0] and v[-1, -1]):
            out[t, 0, 3] = 8.0
            continue
        u = (np.arange(w) / (w - 1) if w > 1 else np.zeros(1))[None, :, None]
        vv = (np.arange(h) / (h - 1) if h > 1 else np.zeros(1))[:, None, None]
        b = (1 - vv) * ((1 - u) * c[0] + u * c[1]) + vv * ((1 - u) * c[2] + u * c[3])
        eps = float(np.linalg.norm(g - b, axis=-1)[v].max()) + 2e-6
        out[t, 0, 3] = eps
        ring = c[[0, 1, 3, 2]]  # around the tile
        for e in range(4):
            m = np.cross(ring[e], ring[(e + 1) % 4])
            lm = np.linalg.norm(m)
            if lm <= 1e-7:
                continue
            m = m / lm
            dots = ring @ m
            if -dots.min() > dots.max():
                m, dots = -m, -dots
            out[t, 4 + e, :3], out[t, 4 + e, 3] = m, dots.min() - eps
    return out


def tri_vertices(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vertex directions ``(P, 3, 3)`` of triangle regions ``{G : G . n_k >= 0}`` from their edge
    normals ``(P, 3, 3)`` (numpy twin of ``vs_tri_vertices``), and ``(P,)`` bool: usable (the three are
    independent, so the region is the cone they span)."""
    n = np.asarray(normals, dtype=np.float64)
    w = np.stack([np.cross(n[:, 2], n[:, 0]), np.cross(n[:, 0], n[:, 1]), np.cross(n[:, 1], n[:, 2])], axis=1)
    lw = np.linalg.norm(w, axis=-1)
    ok = (lw >= 1e-6).all(axis=1)
    w = w / np.maximum(lw, 1e-300)[..., None]
    s = np.einsum("pkc,pkc->pk", w, n[:, [1, 2, 0]])
    w = np.where((s < 0)[..., None], -w, w)
    return w, ok & (np.abs(s) > 1e-4).all(axis=1)


def tile_plane_apart(corners: np.ndarray, normals: np.ndarray, soft: np.ndarray,
                     all_hard: bool = False) -> np.ndarray:
    """Is an all-hard triangle beyond one of a tile's edge planes? numpy twin of
    ``vs_tile_plane_apart``: ``max_k w_k . m < min(L, 0) - 1e-5`` for some plane ``(m, L)`` of
    :func:`tile_corners` (``w_k`` from :func:`tri_vertices`); False for triangles with a ramped edge
    (their masks reach past the region) and without usable vertices. ``(T, P)`` bool."""
    w, ok = tri_vertices(normals)
    s = np.asarray(soft, dtype=np.int64)
    hard = ok & ((((s | (s >> 3)) & 7) == 0) | all_hard)
    planes = corners[:, 4:]
    mu = np.einsum("tec,pkc->tpek", planes[..., :3], w).max(axis=-1)  # (T, P, 4)
    lim = np.minimum(planes[..., 3], 0.0)[:, None, :] - 1e-5
    return (mu < lim).any(axis=-1) & hard[None]


def corner_edge_overlap(corners: np.ndarray, normals: np.ndarray, soft: np.ndarray,
                        all_hard: bool = False) -> np.ndarray:
    """Can a tile reach every hard edge's half-space ``G . n >= 0``, by its corner bound? numpy twin of
    ``vs_corner_edges_overlap``: ``max_k c_k . n + eps >= -1e-6`` for each hard edge (ramped ones pass;
    ``soft`` as in :func:`cone_edge_overlap`). ``corners (T, 4, 4)`` from :func:`tile_corners` ->
    ``(T, P)`` bool."""
    d = np.einsum("tkc,pec->tpek", corners[:, :, :3], normals).max(axis=-1)
    s = np.asarray(soft, dtype=np.int64)
    ramped = (((s | (s >> 3))[:, None] >> np.arange(3)) & 1).astype(bool) & (not all_hard)
    ok = d + corners[:, 0, 3][:, None, None] >= -1e-6
    return (ok | ramped[None]).all(axis=-1)


def cone_edge_overlap(cones: np.ndarray, normals: np.ndarray, soft: np.ndarray | None = None,
                      margin_px: float = MARGIN_PX, all_hard: bool = False) -> np.ndarray:
    """Can a triangle's region meet a tile's cone, by its edges? numpy twin of ``vs_cone_edges_overlap``
    (``soft`` None) and ``vs_cone_edges_overlap_hard``.

    False where the whole cone lies outside one edge's half-space ``G . n >= 0``: ``n . axis < -sin g``
    (``g`` the cone's half-angle, ramp margin included, so no pixel of the tile gets a non-zero mask);
    always True for ``g >= 1.5`` rad (the bound needs ``g < pi / 2``). ``cones (T, 2, 4)`` from
    :func:`tile_cones`, ``normals (P, 3, 3)`` unit edge normals -> ``(T, P)`` bool.

    With ``soft (P,)`` (:class:`~toolkit.raster.primitives.Primitives` bits: ``k`` ramped edge, ``k + 3``
    far fold, ramped too) only the ramped edges take the margin: a hard edge (every edge with
    ``all_hard``, bstep) masks every pixel with ``G . n < 0``, so its limit is ``-sin g0`` with ``g0 = g -
    margin_px * (the tile's largest pixel angle)``, the cone of the pixel centres alone.
    """
    d = np.einsum("tc,pkc->tpk", cones[:, 0, :3], normals)
    lim = -cones[:, 1, 1][:, None, None] - 1e-6
    if soft is not None:
        g0 = np.clip(cones[:, 0, 3] - margin_px * cones[:, 1, 2], 0.0, np.pi / 2)
        lim_hard = -np.sin(g0)[:, None, None] - 1e-6
        s = np.asarray(soft, dtype=np.int64)
        ramped = (((s | (s >> 3))[:, None] >> np.arange(3)) & 1).astype(bool) & (not all_hard)
        lim = np.where(ramped[None], lim, lim_hard)
    return (d >= lim).all(axis=-1) | (cones[:, 0, 3] >= 1.5)[:, None]
