"""Mesh edge topology of the triangle setup (:mod:`toolkit.raster.primitives`): which edges pstep/gpstep
ramp.

Static, once per mesh and cached by content (:func:`edge_topology`, :func:`_topology`; at most
:data:`_TOPOLOGY_CACHE_SIZE` meshes): ``mate (3 F,) int64``, the edge of the one other face sharing
edge ``3 f + k`` (vertices welded by their float64 coordinates, :func:`_weld`), and ``same (3 F,)
bool``. Per frame, from the kept faces in drawing order: :func:`edge_flags` and the ``soft (P,) int64``
bits of :class:`toolkit.raster.primitives.Primitives` (:func:`_soft_bits`). :func:`internal_edges`
computes the same flags from scratch for one set of oriented faces.
"""

from __future__ import annotations

import numpy as np

from toolkit.raster.vec import _ccross, _dot, _length, _planes

SOFT_ALL = 7  # all three edges ramped


def _weld(vertices: np.ndarray) -> np.ndarray:
    """Canonical index per vertex ``(V, 3)``: the same for bit-identical coordinates."""
    if len(vertices) == 0:
        return np.zeros(0, np.int64)
    order = np.lexsort((vertices[:, 2], vertices[:, 1], vertices[:, 0]))
    sv = vertices[order]
    new = np.ones(len(sv), bool)
    new[1:] = np.any(sv[1:] != sv[:-1], axis=1)
    canon = np.empty(len(sv), np.int64)
    canon[order] = order[np.maximum.accumulate(np.where(new, np.arange(len(sv)), 0))]
    return canon


def internal_edges(faces: np.ndarray, vertices: np.ndarray, *, return_folds: bool = False):
    """Which edges of the kept, eye-oriented triangles ``faces (P, 3) int`` are internal.

    Edge ``k`` of face ``(a, b, c)`` runs from vertex ``k`` to vertex ``k + 1`` (``AB, BC, CA``, the
    order of the edge normals). An edge is internal when exactly two of ``faces`` share it and they
    run along it in opposite directions: both were kept and, as oriented with ``det > 0``, they lie
    side by side as seen from the eye (no fold). Silhouettes (a neighbour culled, or facing the other
    way so that the two overlap), mesh borders and non-manifold edges are boundary edges, ramped; at a
    fold (two faces running along the edge in the same direction, on the same side of it as seen: the
    silhouette of a closed mesh drawn without culling) only the first of the two in ``faces`` (the
    nearer) is ramped; the other one is marked here too (and in the folds mask): the fragment stage
    moves its ramp one pixel inwards, so that it adds nothing where the nearer face's ramp is partial
    (summed, two ramps or a ramp and a hard step over-cover the pixels on the silhouette). Vertices are
    matched by their float64 coordinates (an unwelded mesh with duplicated vertices still finds its
    neighbours; identical coordinates give exactly negated edge values, so a hard test there is
    watertight).

    Returns ``(P, 3) bool``: True where the edge is not ramped; with ``return_folds`` also the
    ``(P, 3) bool`` mask of the farther faces' fold edges (a subset of the first).
    """
    faces = np.asarray(faces, dtype=np.int64)
    P = len(faces)
    out = np.zeros((P, 3), bool)
    if P < 2:
        return (out, out.copy()) if return_folds else out
    ids = _weld(np.asarray(vertices, dtype=np.float64))[faces]
    u = ids.ravel()
    v = ids[:, [1, 2, 0]].ravel()
    lo, hi = np.minimum(u, v), np.maximum(u, v)
    key = lo * (int(hi.max()) + 1) + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    fwd = (u < v)[order]
    deg = (u == v)[order]
    n = len(ks)
    start = np.ones(n, bool)
    start[1:] = ks[1:] != ks[:-1]
    gid = np.cumsum(start) - 1
    count = np.bincount(gid)[gid]
    # pairs: the group of two starting at i holds i and i + 1
    first = start & (count == 2)
    i = np.flatnonzero(first)
    pair = (fwd[i] != fwd[i + 1]) & ~deg[i]
    fold = (fwd[i] == fwd[i + 1]) & ~deg[i]
    inner = np.zeros(n, bool)
    inner[i[pair]] = True
    inner[i[pair] + 1] = True
    # a fold (silhouette without culling: both faces on the same side of the edge as seen): the first
    # face in ``faces`` (the nearer, front to back) keeps the ramp, the other one's moves inwards
    inner[i[fold] + 1] = True
    flat = np.zeros(n, bool)
    flat[order] = inner
    if not return_folds:
        return flat.reshape(P, 3)
    far = np.zeros(n, bool)
    far[i[fold] + 1] = True
    fl = np.zeros(n, bool)
    fl[order] = far
    return flat.reshape(P, 3), fl.reshape(P, 3)


_TOPOLOGY_CACHE: dict = {}
_TOPOLOGY_CACHE_SIZE = 8
# (id(faces), id(vertices)) -> (copies of both, content key): the same arrays frame after frame are
# compared with the copies (exact, about 0.5 ms at 100k faces) instead of being hashed again (4-8 ms)
_TOPOLOGY_BY_ID: dict = {}


def _topology(faces: np.ndarray, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`edge_topology` plus ``code (3 F,) int64``: ``2 mate_face + same`` per stored edge, -2 where
    the edge has no mate (what :func:`_edge_columns` reads per frame)."""
    ident = (id(faces), id(vertices))
    seen = _TOPOLOGY_BY_ID.get(ident)
    if seen is not None:
        f0, v0, key = seen
        if (f0.shape == np.shape(faces) and v0.shape == np.shape(vertices) and np.array_equal(f0, faces)
                and np.array_equal(v0, vertices) and key in _TOPOLOGY_CACHE):
            return _TOPOLOGY_CACHE[key]
    faces_c = np.ascontiguousarray(faces, dtype=np.int64)
    vertices_c = np.ascontiguousarray(vertices, dtype=np.float64)
    key, hit = _topology_of_content(faces_c, vertices_c)
    if len(_TOPOLOGY_BY_ID) >= _TOPOLOGY_CACHE_SIZE:
        _TOPOLOGY_BY_ID.pop(next(iter(_TOPOLOGY_BY_ID)))
    _TOPOLOGY_BY_ID[ident] = (faces_c.copy(), vertices_c.copy(), key)
    return hit


def _topology_of_content(faces_c: np.ndarray, vertices_c: np.ndarray):
    """``(content key, topology)`` of contiguous int64 faces and float64 vertices, through
    :data:`_TOPOLOGY_CACHE` (hashed by content)."""
    import hashlib

    key = (faces_c.shape, vertices_c.shape, hashlib.blake2b(faces_c.data, digest_size=16).digest(),
           hashlib.blake2b(vertices_c.data, digest_size=16).digest())
    hit = _TOPOLOGY_CACHE.get(key)
    if hit is None:
        mate, same = _mesh_topology(faces_c, vertices_c)
        code = np.where(mate >= 0, 2 * (mate // 3) + same, -2)
        if len(_TOPOLOGY_CACHE) >= _TOPOLOGY_CACHE_SIZE:
            _TOPOLOGY_CACHE.pop(next(iter(_TOPOLOGY_CACHE)))
        hit = _TOPOLOGY_CACHE[key] = (mate, same, code)
    return key, hit


def edge_topology(faces: np.ndarray, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The static edge adjacency of a mesh, cached by content (computed once per mesh, not per frame).

    Edge ``3 f + k`` runs from vertex ``k`` to ``k + 1`` of face ``f``, in the stored winding. Returns
    ``mate (3 F,) int``: the edge of the one other face sharing it (vertices matched by their float64
    coordinates), or -1 for a border, a non-manifold (three or more faces) or a degenerate edge; and
    ``same (3 F,) bool``: the two run in the same direction (an inconsistently wound neighbour).
    """
    return _topology(faces, vertices)[:2]


def _mesh_topology(faces: np.ndarray, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    F = len(faces)
    mate = np.full(3 * F, -1, np.int64)
    same = np.zeros(3 * F, bool)
    if F:
        ids = _weld(vertices)[faces]
        u = ids.ravel()
        v = ids[:, [1, 2, 0]].ravel()
        lo, hi = np.minimum(u, v), np.maximum(u, v)
        order = np.argsort(lo * (int(hi.max()) + 1) + hi, kind="stable")
        ks = (lo * (int(hi.max()) + 1) + hi)[order]
        start = np.ones(len(ks), bool)
        start[1:] = ks[1:] != ks[:-1]
        gid = np.cumsum(start) - 1
        count = np.bincount(gid)[gid]
        i = np.flatnonzero(start & (count == 2))
        i = i[u[order[i]] != v[order[i]]]  # degenerate edges have no mate
        a, b = order[i], order[i + 1]
        mate[a], mate[b] = b, a
        same[a] = same[b] = (u[a] < v[a]) == (u[b] < v[b])
    return mate, same


def _drawn_table(kept: np.ndarray, flipped: np.ndarray, n_faces: int) -> np.ndarray:
    """``(n_faces + 1,) int64``: ``2 rank + flipped`` of each drawn face, -1 for the others and at index
    -1 (where :func:`_edge_columns` looks up "no mate")."""
    drawn = np.full(n_faces + 1, -1, np.int64)
    drawn[kept] = 2 * np.arange(len(kept)) + flipped
    return drawn


def _edge_columns(code: np.ndarray, drawn: np.ndarray, kept: np.ndarray, flipped: np.ndarray, r0: int = 0):
    """Per drawn slot ``k``: ``(inner_k, far_k)`` ``(n,) bool`` (see :func:`edge_flags`) of the kept faces
    ``kept (n,)`` (drawing ranks ``r0, r0 + 1, ...``), from the ``code`` of :func:`_topology` and the
    frame's :func:`_drawn_table`, which gives a mate's drawing rank and orientation in one gather.

    Slot ``k`` of a face drawn with B and C swapped is its stored edge ``2 - k``, run backwards.
    """
    fl = flipped.astype(np.int64)
    uniform = len(fl) == 0 or bool(fl.min() == fl.max())  # culled: every kept face is flipped
    f0 = int(fl[0]) if len(fl) else 0
    e0 = 3 * kept
    rank2 = 2 * np.arange(r0, r0 + len(kept))
    out = []
    for k in range(3):
        m = code[e0 + (k + f0 * (2 - 2 * k) if uniform else k + fl * (2 - 2 * k))]
        d = drawn[m >> 1]  # the mate's 2 rank + flipped; -1: no mate, or the mate is not drawn
        has = d >= 0
        same = (m ^ d ^ (f0 if uniform else fl)) & 1  # the same run direction as drawn: a fold
        cur_same = same.astype(bool)
        pair = has & ~cur_same
        fold_far = has & cur_same & (d < rank2)  # the mate is drawn first: it is nearer
        out.append((pair | fold_far, fold_far))
    return out


def edge_flags(mate: np.ndarray, same: np.ndarray, kept: np.ndarray, flipped: np.ndarray, n_faces: int):
    """Per-frame edge flags of the kept faces from the static topology (see :func:`internal_edges`).

    ``kept (P,) int``: original face indices, in drawing order (front to back); ``flipped (P,) bool``:
    drawn with B and C swapped. Returns ``(inner (P, 3) bool, far (P, 3) bool)`` for the drawn slots:
    inner where the edge is not ramped (shared with a kept face seen side by side, or the farther face
    of a fold), far where the face is the farther one of a fold.
    """
    code = np.where(mate >= 0, 2 * (mate // 3) + same, -2)
    kept, flipped = np.asarray(kept, dtype=np.int64), np.asarray(flipped, dtype=bool)
    cols = _edge_columns(code, _drawn_table(kept, flipped, n_faces), kept, flipped)
    return np.stack([c[0] for c in cols], axis=1), np.stack([c[1] for c in cols], axis=1)


def _soft_bits(code: np.ndarray, kept: np.ndarray, flipped: np.ndarray, n_faces: int) -> np.ndarray:
    """``soft (P,) int64`` (see :class:`Primitives`): bit ``k`` for a ramped slot, ``k + 3`` for a far fold."""
    soft = np.full(len(kept), SOFT_ALL, np.int64)
    for k, (inner, far) in enumerate(_edge_columns(code, _drawn_table(kept, flipped, n_faces), kept, flipped)):
        soft -= inner.astype(np.int64) << k
        soft += far.astype(np.int64) << (k + 3)
    return soft


# -- closed parts: the back faces whose culling changes nothing -------------------------------------------
#: ``cull_back`` values of the rasterizer: False (every face drawn, two-sided), True (every mesh's back
#: faces culled), "auto" (the default: a closed part's back faces where the eye cannot see any of them,
#: :func:`auto_cull`)
CULL_MODES = (False, True, "auto")
# the parts of a mesh, per cached topology: id(mate) -> (mate, parts); mate is the array that
# _TOPOLOGY_CACHE holds under the mesh's content key, so the same content finds its parts again
_PARTS_CACHE: dict = {}
_WINDING_TOL = 0.25  # a winding number this close to an integer is that integer (it is one, up to rounding)


def check_cull(cull_back) -> None:
    from toolkit.errors import InputError

    if not (isinstance(cull_back, (bool, np.bool_)) or (isinstance(cull_back, str) and cull_back == "auto")):
        raise InputError(f"cull_back {cull_back!r} (allowed: False, True, 'auto')")


def resolve_cull(cull_back, hsr: str):
    """``cull_back`` for a frame in the hidden-surface mode ``hsr``: "auto" rests on occlusion (a back
    face it culls lies behind a front face), so in the "sum" mode, which adds every surface, it culls
    nothing."""
    if isinstance(cull_back, str) and hsr == "sum":
        return False
    return cull_back


def closed_parts(faces: np.ndarray, vertices: np.ndarray, topology=None):
    """The connected parts of a mesh (faces joined by the mates of :func:`edge_topology`), computed once
    per mesh content and cached with its topology.

    Returns a namespace: ``label (F,) int64`` the part of each face; ``winding``: the last winding
    numbers :func:`auto_cull` computed (part -> (eye, winding number, radius it holds within)); per
    part ``usable (C,) bool``
    (closed: every edge of it has a mate running the other way, so it is a consistently oriented
    closed surface, and of a volume not negligible against its faces'), ``outward (C,) bool`` (its
    signed volume, ``sum det[A, B, C] / 6`` in the stored winding, is positive: the normals
    ``(B - A) x (C - A)`` point out of it) and the bounding box ``lo, hi (C, 3)`` of its vertices.
    ``topology``: the mesh's :func:`_topology`, if the caller holds it.
    """
    from types import SimpleNamespace

    mate, same, _ = _topology(faces, vertices) if topology is None else topology
    hit = _PARTS_CACHE.get(id(mate))
    if hit is not None and hit[0] is mate:
        return hit[1]
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    faces = np.asarray(faces, dtype=np.int64)
    vertices = np.asarray(vertices, dtype=np.float64)
    F = len(faces)
    e = np.flatnonzero(mate >= 0)
    graph = coo_matrix((np.ones(len(e), np.int8), (e // 3, mate[e] // 3)), shape=(F, F))
    C, label = connected_components(graph, directed=False)
    label = label.astype(np.int64)
    bad = ((mate < 0) | same).reshape(F, 3).any(axis=1)
    closed = np.bincount(label, weights=bad, minlength=C) == 0
    a, b, c = (vertices[faces[:, k]] for k in range(3))  # (F, 3) corners
    order = np.argsort(label, kind="stable")
    starts = np.searchsorted(label[order], np.arange(C))
    lo = np.minimum.reduceat(np.minimum(np.minimum(a, b), c)[order], starts, axis=0)
    hi = np.maximum.reduceat(np.maximum(np.maximum(a, b), c)[order], starts, axis=0)
    # the signed volume about each part's box centre (a closed part's is the same about any point)
    centre = (0.5 * (lo + hi))[label]
    det = _dets(a - centre, b - centre, c - centre)
    vol = np.bincount(label, weights=det, minlength=C)
    size = np.bincount(label, weights=np.abs(det), minlength=C)
    parts = SimpleNamespace(label=label, usable=closed & (np.abs(vol) > 1e-9 * size), outward=vol > 0,
                            lo=lo, hi=hi, n=C, winding={})
    if len(_PARTS_CACHE) >= _TOPOLOGY_CACHE_SIZE:
        _PARTS_CACHE.pop(next(iter(_PARTS_CACHE)))
    _PARTS_CACHE[id(mate)] = (mate, parts)
    return parts


def _dets(a, b, c) -> np.ndarray:
    """``det[a, b, c] = a . (b x c)`` per row of three ``(F, 3)`` arrays (the column helpers of
    :mod:`toolkit.raster.vec`)."""
    return _dot(_planes(a), _ccross(_planes(b), _planes(c)))


def winding_numbers(faces: np.ndarray, vertices: np.ndarray, point, label: np.ndarray, n: int) -> np.ndarray:
    """The winding number ``(n,)`` of each part ``label`` of the triangles about ``point (3,)``: the sum of
    their signed solid angles over 4 pi (van Oosterom and Strackee: ``tan(O / 2) = a . (b x c) /
    (|a| |b| |c| + (a . b) |c| + (a . c) |b| + (b . c) |a|)``, ``a, b, c`` the corners relative to the
    point, float64). +1 inside a part whose normals point out, -1 inside one whose normals point in."""
    corners = np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]
    return _windings(corners - np.asarray(point, dtype=np.float64), label, n)


def _windings(rel: np.ndarray, label: np.ndarray, n: int) -> np.ndarray:
    """:func:`winding_numbers` of corners ``rel (F, 3, 3)`` already relative to the point."""
    a, b, c = (_planes(rel[:, k]) for k in range(3))
    la, lb, lc = _length(a), _length(b), _length(c)
    num = _dot(a, _ccross(b, c))
    den = la * lb * lc + _dot(a, b) * lc + _dot(a, c) * lb + _dot(b, c) * la
    return np.bincount(label, weights=2.0 * np.arctan2(num, den), minlength=n) / (4.0 * np.pi)


def auto_cull(faces: np.ndarray, vertices: np.ndarray, eye, parts=None) -> "bool | np.ndarray":
    """Which faces of a mesh to cull as back faces, seen from ``eye (3,)``, so that the picture cannot
    change (``cull_back="auto"``): the faces of each usable part (:func:`closed_parts`) where the eye
    lies at the part's lowest winding number: outside a part whose normals point out (an object), inside
    one whose normals point in (a room). From there every ray's first crossing of the part enters it
    through a face towards the eye, so each back face lies behind a front face of its own part.

    The eye outside a part's bounding box is outside the part (O(parts) per frame, the boxes are
    cached); only the parts whose box holds the eye sum their solid angles (O(faces of those parts)).
    A winding number off an integer (the eye on the surface) culls nothing of that part. Assumes the
    parts do not intersect themselves (winding numbers 0 and +-1 only), as a mesh that bounds a solid.

    Returns True (every face), False (none) or a ``(F,) bool`` mask. ``parts``: the mesh's
    :func:`closed_parts`, if the caller holds them.
    """
    if len(faces) == 0:
        return False
    p = closed_parts(faces, vertices) if parts is None else parts
    if not p.usable.any():
        return False
    eye = np.asarray(eye, dtype=np.float64).reshape(3)
    pad = 1e-9 * (np.abs(p.lo) + np.abs(p.hi) + (p.hi - p.lo)).max(axis=1, keepdims=True)
    in_box = np.all((eye >= p.lo - pad) & (eye <= p.hi + pad), axis=1)
    ok = p.usable & p.outward & ~in_box  # an object the eye is outside of
    check = p.usable & in_box
    if check.any():
        w = _part_windings(p, faces, vertices, eye, np.flatnonzero(check))
        at_low = np.where(p.outward, np.abs(w) < _WINDING_TOL, np.abs(w + 1.0) < _WINDING_TOL)
        ok |= check & at_low
    if ok.all():
        return True
    if not ok.any():
        return False
    return ok[p.label]


def _part_windings(p, faces, vertices, eye, parts: np.ndarray) -> np.ndarray:
    """The winding numbers ``(C,)`` about ``eye`` of the parts ``parts`` of :func:`closed_parts` ``p``
    (others 0), each summed again only when the eye has left the ball in which the last sum holds: the
    number changes only where the eye crosses the surface, and no face comes nearer than its bounding
    ball (about its centroid), so the ball of radius ``min over the faces (|eye - centroid| - radius)``
    is free of the surface. A tracked viewer inside a room mesh sums its faces once, not every frame."""
    w = np.zeros(p.n)
    need = []
    for k in parts.tolist():
        hit = p.winding.get(k)
        if hit is not None and float(np.linalg.norm(eye - hit[0])) < hit[2]:
            w[k] = hit[1]
        else:
            need.append(k)
    if need:
        sel = np.isin(p.label, need)
        lab = p.label[sel]
        rel = np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)[sel]] - eye
        w_new = _windings(rel, lab, p.n)
        centroid = rel.mean(axis=1)
        radius = np.sqrt(((rel - centroid[:, None]) ** 2).sum(axis=2)).max(axis=1)
        clear = np.sqrt((centroid ** 2).sum(axis=1)) - radius
        free = np.full(p.n, np.inf)
        np.minimum.at(free, lab, clear)
        for k in need:
            w[k] = w_new[k]
            p.winding[k] = (eye.copy(), float(w_new[k]), float(free[k]))
    return w


def _source(mesh):
    """``(faces, vertices, pose)`` to compute what a rigid motion keeps from: the source mesh of a copy
    moved by :meth:`toolkit.raster.scene.Scene.at` (its pose), else the mesh itself (pose None)."""
    rigid = getattr(mesh, "rigid", None)
    if rigid is not None:
        src, pose = rigid
        # the moved copy's faces are a view of the source's (Mesh.__post_init__ reshapes them)
        if (src.faces.shape == mesh.faces.shape and src.vertices.shape == mesh.vertices.shape
                and np.may_share_memory(src.faces, mesh.faces)):
            return src.faces, src.vertices, pose
    return mesh.faces, mesh.vertices, None


_MESH_CACHE = "_vstk_topology"  # the attribute of a Mesh that holds its topology and parts (see _held)


def _held(mesh):
    """``(faces, vertices, pose, entry)``: the mesh's (or a moved copy's source's) topology entry, a dict
    with ``"topology"`` (:func:`_topology`) and, once asked for, ``"parts"`` (:func:`closed_parts`). It
    is kept on the mesh object itself, checked against copies of its faces and vertices (a change in
    place recomputes it), so that a scene of many meshes keeps every mesh's (the global caches hold
    the last :data:`_TOPOLOGY_CACHE_SIZE` only, and a scene of more meshes recomputed them every frame)."""
    faces, vertices, pose = _source(mesh)
    owner = mesh.rigid[0] if pose is not None else mesh
    e = owner.__dict__.get(_MESH_CACHE)
    if (e is not None and e["faces"] is faces and e["vertices"] is vertices
            and e["f0"].shape == faces.shape and e["v0"].shape == vertices.shape
            and np.array_equal(e["f0"], faces) and np.array_equal(e["v0"], vertices)):
        return faces, vertices, pose, e
    f0 = np.array(faces, dtype=np.int64, copy=True)
    v0 = np.array(vertices, dtype=np.float64, copy=True)
    e = {"faces": faces, "vertices": vertices, "f0": f0, "v0": v0, "topology": _topology_of_content(f0, v0)[1]}
    owner.__dict__[_MESH_CACHE] = e
    return faces, vertices, pose, e


def mesh_topology(mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_topology` of a mesh; a moved copy takes its source's (a rigid motion with a positive
    uniform scale moves bit-identical vertices alike and keeps every face's winding), so an animated
    mesh is not welded and matched again every frame."""
    return _held(mesh)[3]["topology"]


def mesh_auto_cull(mesh, eye) -> "bool | np.ndarray":
    """:func:`auto_cull` of a mesh seen from ``eye (3,)``; a moved copy decides in its source's frame,
    with the eye moved back (``pivot + R^T (eye - pivot - translate) / scale``): the parts, their
    orientation and the winding numbers do not change under the motion, so the cached parts serve
    every frame."""
    faces, vertices, pose, e = _held(mesh)
    if len(faces) == 0:
        return False
    if "parts" not in e:
        e["parts"] = closed_parts(faces, vertices, e["topology"])
    if pose is not None:
        eye = (np.asarray(eye, dtype=np.float64).reshape(3) - pose.pivot - pose.translate) @ pose.rotation
        eye = eye / pose.scale + pose.pivot
    return auto_cull(faces, vertices, eye, parts=e["parts"])
