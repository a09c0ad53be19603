"""Per-primitive setup in float64 [F (1), (4)-(9), (13), (16)].

Every vertex is moved into the eye's frame (``V - eye``) in float64 before anything else, so world
coordinates far from the origin lose nothing; only these eye-relative quantities go to float32.

Triangle ``A, B, C`` (eye-relative):

- winding: ``det[A, B, C] = A . (B x C)``; for ``det < 0`` the three tests would select the antipodal
  ghost triangle, so B and C (and their attributes) are swapped: every triangle is drawn two-sided with
  ``det > 0``; ``cull_back`` culls back faces, those whose outward normal ``(B - A) x (C - A)`` points
  away from the eye (``det > 0`` before the swap): of every mesh (True), or (``"auto"``, the default)
  of the closed parts where no ray from the eye reaches a back face first (:func:`auto_cull`); ``|det[A^, B^, C^]| <= 1e-12`` (the eye in the plane,
  an edge-on triangle of zero solid angle) is culled, as is a vertex at the eye;
- edge normals ``n_1 = (A x B)^, n_2 = (B x C)^, n_3 = (C x A)^`` and their lengths ``l_i = |.|``:
  two triangles sharing an edge compute ``A x B`` and ``B x A`` from the same float64 numbers, so their
  edge values are exactly negated (watertight);
- miter / bounding cap (4)-(5): the smallest circle around ``A^, B^, C^``, centre ``S``; the cap is
  ``G . S^ >= |S|``;
- fragment data: with ``e_i = G . (edge cross products)``, ``G . N' = sum(e_i)`` where
  ``N' = A x B + B x C + C x A`` (the plane normal towards the eye's far side), ``A . N' = det``, so the
  distance is ``r = det / sum(e_i)`` and the barycentrics are ``(b_A, b_B, b_C) = (e_2, e_3, e_1) / sum(e)``.
  ``r`` is clamped to ``[distance to the plane, farthest vertex]`` (finite at grazing angles);
- edge adjacency (:func:`internal_edges`, per mesh, after culling and orienting): pstep/gpstep ramp
  only the boundary edges (``soft`` bits); an edge shared with a kept neighbour seen side by side is
  tested hard (``g > 0``, ties by :func:`toolkit.raster.steps.tie_break`), so each pixel centre goes
  to exactly one of the two. Ramping internal edges too made the summed masks (``min(1, sum)``) of the
  small triangles meeting near a silhouette vertex over-cover the pixels just outside a closed mesh.

The per-primitive 4x3 matrix of [F (6)] is ``(n_1, n_2, n_3, S^)`` with the cap cosine beside it.

Per frame (:func:`_setup_mesh`), in passes of :data:`CHUNK_ROWS` rows on ``(x, y, z)`` column triples:
the eye-relative vertices with their lengths and unit vectors, once per vertex (:func:`_vertex_tables`);
winding and culling per face; the sort key per kept face; then every field of the kept faces in
front-to-back order, written straight into the output arrays. The mesh's edge adjacency is computed
once and cached (:func:`edge_topology`); per frame only the kept faces' flags are looked up
(:func:`_soft_bits`). The results are bit-identical to a row-wise ``np.cross``/``np.einsum``
formulation of the same formulas: the column code keeps its operation order (``np.einsum`` sums a last
axis of 3 as ``(x + z) + y``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from toolkit.raster.topology import (  # noqa: F401  (re-exported: imported from here)
    SOFT_ALL,
    _soft_bits,
    _topology,
    auto_cull,
    check_cull,
    mesh_auto_cull,
    mesh_topology,
    edge_flags,
    edge_topology,
    internal_edges,
)
from toolkit.raster.vec import (  # noqa: F401  (re-exported: imported from here)
    _ccross,
    _cross,
    _cunit,
    _dot,
    _eye_distance,
    _length,
    eye_distance_to_triangle,
    miter_cap,
)
from toolkit.shading.lighting import shade

TRI, LINE, PARTICLE = 0, 1, 2
FLAG_NORMAL, FLAG_TEXTURE, FLAG_BUMP = 1, 2, 4
DET_EPS = 1e-12


@dataclasses.dataclass
class Primitives:
    """Flat float64 arrays, one row per primitive (P rows), in front-to-back order of ``key``.

    kind (P,) int (0 triangle, 1 line, 2 particle); cap (P, 4) ``(S^, |S|)``; n (P, 3, 3) edge normals
    (line: ``n[:, 0]`` the plane normal; particle: unused); elen (P, 3); det, rmin, rmax (P,);
    pos (P, 3, 3) eye-relative vertices (line: A, B; particle: centre); radius (P,) (particle);
    width (P,) pixels (line); color (P, 3, 3), normal (P, 3, 3), uv (P, 3, 2) per vertex;
    tangent (P, 2, 3) ``dP/du, dP/dv``; material (P,) int; flags (P,) int; key (P,) metres;
    soft (P,) int: bit ``k`` set where triangle edge ``k`` (``n[:, k]``) is a boundary edge that
    pstep/gpstep ramp; clear on an internal edge (see :func:`internal_edges`), tested hard; bit ``k + 3``:
    the farther face of a fold, its ramp moved one pixel inwards.
    """

    kind: np.ndarray
    cap: np.ndarray
    n: np.ndarray
    elen: np.ndarray
    det: np.ndarray
    rmin: np.ndarray
    rmax: np.ndarray
    pos: np.ndarray
    radius: np.ndarray
    width: np.ndarray
    color: np.ndarray
    normal: np.ndarray
    uv: np.ndarray
    tangent: np.ndarray
    material: np.ndarray
    flags: np.ndarray
    key: np.ndarray
    soft: np.ndarray

    def __len__(self) -> int:
        return len(self.kind)

    def take(self, idx) -> "Primitives":
        return Primitives(**{f.name: getattr(self, f.name)[idx] for f in dataclasses.fields(self)})

    @staticmethod
    def concat(parts: list["Primitives"]) -> "Primitives":
        return Primitives(**{f.name: np.concatenate([getattr(p, f.name) for p in parts])
                             for f in dataclasses.fields(Primitives)})


FIELDS = tuple(f.name for f in dataclasses.fields(Primitives))


class JoinedPrimitives:
    """Several :class:`Primitives` one after the other, read as one: a field is joined the first time it
    is read (then kept). A frame's GL setup packs the parts one by one (``parts``) and reads only the
    small fields of the whole (cap, kind, flags, width), so 60k lines and particles are not copied
    into one set of arrays first (~10-20 ms a frame)."""

    def __init__(self, parts: list[Primitives]):
        self.parts = parts
        self._n = sum(len(p) for p in parts)

    def __len__(self) -> int:
        return self._n

    def __getattr__(self, name: str):
        if name not in FIELDS:
            raise AttributeError(name)
        value = np.concatenate([getattr(p, name) for p in self.parts])
        setattr(self, name, value)
        return value

    def joined(self) -> Primitives:
        return Primitives(**{k: getattr(self, k) for k in FIELDS})

    def take(self, idx) -> Primitives:
        return self.joined().take(idx)


#: each field's shape per primitive (the layout of :class:`Primitives`) and the integer fields
FIELD_SHAPES = dict(kind=(), cap=(4,), n=(3, 3), elen=(3,), det=(), rmin=(), rmax=(), pos=(3, 3), radius=(),
                    width=(), color=(3, 3), normal=(3, 3), uv=(3, 2), tangent=(2, 3), material=(), flags=(),
                    key=(), soft=())
INT_FIELDS = ("kind", "material", "flags", "soft")


def _empty(P: int, lazy: bool = False, **given) -> dict:
    """The fields of ``P`` primitives: ``given`` arrays, zeros for the others (soft: all ramped); with
    ``lazy`` the others are read-only broadcast views of one value (nothing allocated)."""
    out = {}
    for k, shape in FIELD_SHAPES.items():
        if k in given:
            out[k] = given[k]
            continue
        dtype = np.int64 if k in INT_FIELDS else np.float64
        fill = dtype(SOFT_ALL if k == "soft" else 0)
        if lazy:
            out[k] = np.broadcast_to(fill, (P,) + shape)
        else:
            out[k] = np.full((P,) + shape, fill) if fill else np.zeros((P,) + shape, dtype)
    return out


#: rows per chunk of the per-triangle setup: small enough that a chunk's temporaries stay in the CPU
#: caches (a third less time than 16k-row chunks), large enough that numpy's per-call overhead is small
CHUNK_ROWS = 1 << 12
#: worker threads of the setup's chunks (None: one per CPU core). One by default: on the 2-core VM two
#: threads made the setup slower (47 against 33 ms at 100k triangles), not faster: a chunk's numpy
#: calls last a few microseconds each, and the threads hand the GIL back and forth between them
SETUP_THREADS = 1


def _chunked(count: int, fn, threads=None) -> None:
    """``fn(i0, i1)`` over ``range(count)`` in chunks of :data:`CHUNK_ROWS`, on ``threads`` worker
    threads (default :data:`SETUP_THREADS`; 0 or None: as :func:`toolkit.projection.maps.run_chunks`).

    Each row's arithmetic does not depend on the chunking or the threads: the results are the same.
    """
    from toolkit.projection.maps import run_chunks

    threads = SETUP_THREADS if threads is None else threads
    if count <= CHUNK_ROWS or threads == 1:
        for i0 in range(0, count, CHUNK_ROWS):
            fn(i0, min(count, i0 + CHUNK_ROWS))
        return
    run_chunks(count, CHUNK_ROWS, fn, threads=threads or None)




def _triangle_rows(A, B, C, a_hat, b_hat, c_hat, la, lb, lc, out: dict, sl: slice) -> None:
    """The geometric rows of oriented triangles (``det > 0``) into ``out[...][sl]`` (see
    :func:`setup_triangles` for the fields); ``out["ok"]`` is False where the miter cap is degenerate."""
    _, _, _, out["ok"][sl] = miter_cap(a_hat, b_hat, c_hat, out["cap"][sl])
    e = (_ccross(A, B), _ccross(B, C), _ccross(C, A))
    n, elen = out["n"][sl], out["elen"][sl]
    for i in range(3):
        _cunit(e[i], (n[:, i, 0], n[:, i, 1], n[:, i, 2]), elen[:, i])
    det = out["det"][sl]
    det[...] = _dot(A, e[1])
    Np = []
    for k in range(3):  # N' = sum of the e_i
        x = e[0][k] + e[1][k]
        Np.append(np.add(x, e[2][k], out=x))
    lnp = _length(Np)
    rmax = np.maximum(np.maximum(la, lb), lc, out=out["rmax"][sl])
    # The nearest point of the triangle to the eye bounds every fragment's distance from below (the
    # plane distance alone does not: near a silhouette, a plane seen almost edge-on passes close to
    # the eye and an extrapolated edge-pixel depth would win the depth test).
    rmin = _eye_distance(A, B, C, det / np.where(lnp > 0, lnp, 1.0))
    np.minimum(rmin, rmax, out=out["rmin"][sl])
    pos = out["pos"][sl]
    for k in range(3):
        pos[:, 0, k], pos[:, 1, k], pos[:, 2, k] = A[k], B[k], C[k]


def _centroid_distance(A, B, C) -> np.ndarray:
    """The sort key: ``|(A + B + C) / 3|`` (A, B, C oriented: the sum's order is the drawn one)."""
    return _length(tuple(((A[k] + B[k]) + C[k]) / 3.0 for k in range(3)))


def _vertex_tables(vertices: np.ndarray, eye=None, threads=None) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex, once (not per corner), of the eye-relative ``vertices - eye`` (``(V, 3)``; ``eye``
    None: already eye-relative): ``(V, 4) float64`` rows ``(x, y, z, |V|)`` and ``(V^, |V| > 0)``. Rows
    of 32 bytes: numpy gathers them 4 times faster than 64-byte rows (and than 3 separate columns)."""
    rel = np.asarray(vertices, dtype=np.float64)
    pos, hat = np.empty((len(rel), 4)), np.empty((len(rel), 4))

    def fill(i0, i1):
        if eye is None:
            v = tuple(rel[i0:i1, k] for k in range(3))
        else:  # column by column: the same float64 differences as rel - eye
            v = tuple(rel[i0:i1, k] - eye[k] for k in range(3))
        h = hat[i0:i1]
        _, lv = _cunit(v, (h[:, 0], h[:, 1], h[:, 2]), pos[i0:i1, 3])
        h[:, 3] = lv > 0
        for k in range(3):
            pos[i0:i1, k] = v[k]

    _chunked(len(rel), fill, threads)
    return pos, hat


def _corner(table: np.ndarray, idx: np.ndarray) -> tuple[tuple, np.ndarray]:
    """Rows ``idx (n,)`` of a table of :func:`_vertex_tables`: ``((x, y, z), w)`` column views."""
    g = np.take(table, idx, axis=0)
    return (g[:, 0], g[:, 1], g[:, 2]), g[:, 3]


def _front_to_back(key: np.ndarray) -> np.ndarray:
    """``np.argsort(key, kind="stable")``: the SIMD quicksort where the keys are distinct (then every
    sort gives the same order), the stable sort where some are equal (ties in input order)."""
    order = np.argsort(key)
    sk = key[order]
    if len(sk) > 1 and not np.all(sk[1:] > sk[:-1]):  # a tie (or a NaN)
        order = np.argsort(key, kind="stable")
    return order


def _setup_mesh(rel: np.ndarray, faces: np.ndarray, *, eye=None, cull_back, sort: bool, threads=None):
    """The triangle setup of one mesh: ``rel - eye (V, 3) float64`` eye-relative vertices (``eye`` None:
    ``rel`` is eye-relative already), ``faces (F, 3) int``; ``cull_back`` a bool (every face) or a
    ``(F,) bool`` mask (the faces whose back side is culled, :func:`toolkit.raster.topology.auto_cull`).

    Per vertex (once, not per corner): ``|V|`` and ``V^`` (:func:`_vertex_tables`). Per face: winding
    and culling. Per kept face: the sort key, then (``sort``: in front-to-back order, so that the output
    rows need no reordering) every geometric field. The three passes run in chunks of
    :data:`CHUNK_ROWS` rows (their temporaries stay in the CPU caches), on ``threads`` worker threads
    (default :data:`SETUP_THREADS`).

    Returns ``(fields, kept, fk, flipped)``: ``fields`` as in :func:`setup_triangles`, one row per kept
    face in output order; ``kept (P,) int64`` their face indices; ``fk (P, 3) int64`` their vertex
    indices as drawn (B and C swapped where flipped); ``flipped (F,) bool`` (``det[A, B, C] < 0``).
    """
    faces = np.asarray(faces, dtype=np.int64)
    F = len(faces)
    cull_mask = None if isinstance(cull_back, (bool, np.bool_)) else np.asarray(cull_back, dtype=bool)
    vpos, vhat = _vertex_tables(rel, None if eye is None else np.asarray(eye, dtype=np.float64), threads)
    check_v = not vhat[:, 3].all()
    keep = np.empty(F, bool)
    flipped = np.empty(F, bool)

    def orient(i0, i1):
        (a_hat, a_ok), (b_hat, b_ok), (c_hat, c_ok) = (_corner(vhat, faces[i0:i1, k]) for k in range(3))
        det_hat = _dot(a_hat, _ccross(b_hat, c_hat))
        fl = det_hat < 0
        kp = np.abs(det_hat) > DET_EPS
        if check_v:
            kp &= (a_ok > 0) & (b_ok > 0) & (c_ok > 0)
        # Outward normals follow the stored winding, N = (B - A) x (C - A) (trimesh / OpenGL CCW).
        # N faces the eye when N . (eye - A) = -det[A, B, C] > 0, so the front faces are the ones
        # with det < 0 (flipped below) and the back faces, culled, are those with det > 0.
        if cull_mask is not None:
            kp &= fl | ~cull_mask[i0:i1]
        elif cull_back:
            kp &= fl
        flipped[i0:i1], keep[i0:i1] = fl, kp

    _chunked(F, orient, threads)
    # everything below runs on the triangles kept so far (culling first halves a closed mesh's work)
    kept = np.flatnonzero(keep)
    fl = flipped[kept]
    # the drawn corners' vertex indices, one column each (8-byte gathers are numpy's fast ones)
    fa, fb, fc = (np.take(faces[:, k], kept) for k in range(3))
    if fl.all():  # every kept triangle is drawn with det > 0: B and C swapped where det < 0
        fb, fc = fc, fb
    elif fl.any():
        fb, fc = np.where(fl, fc, fb), np.where(fl, fb, fc)
    P = len(kept)
    key = np.empty(P)

    def keys(i0, i1):
        key[i0:i1] = _centroid_distance(*(_corner(vpos, f[i0:i1])[0] for f in (fa, fb, fc)))

    _chunked(P, keys, threads)
    if sort:
        # front to back by centroid distance, ties in the mesh's face order (stable), after culling
        order = _front_to_back(key)
        kept, fa, fb, fc, key = (np.take(x, order) for x in (kept, fa, fb, fc, key))
    out = dict(cap=np.empty((P, 4)), n=np.empty((P, 3, 3)), elen=np.empty((P, 3)), det=np.empty(P),
               rmin=np.empty(P), rmax=np.empty(P), pos=np.empty((P, 3, 3)), ok=np.empty(P, bool))

    def rows(i0, i1):
        idx = [f[i0:i1] for f in (fa, fb, fc)]
        (A, la), (B, lb), (C, lc) = (_corner(vpos, i) for i in idx)
        a_hat, b_hat, c_hat = (_corner(vhat, i)[0] for i in idx)
        _triangle_rows(A, B, C, a_hat, b_hat, c_hat, la, lb, lc, out, slice(i0, i1))

    _chunked(P, rows, threads)
    fk = np.stack([fa, fb, fc], axis=1)
    out["key"] = key
    ok = out.pop("ok")
    if not ok.all():
        out = {k: v[ok] for k, v in out.items()}
        kept, fk = kept[ok], fk[ok]
    return out, kept, fk, flipped


def setup_triangles(A, B, C, *, cull_back: bool = False, threads=None) -> tuple[dict, np.ndarray, np.ndarray]:
    """Set up eye-relative triangles ``A, B, C (n, 3) float64``.

    Returns ``(fields, keep, flipped)``: ``fields`` holds the geometric rows for the kept triangles,
    in input order: cap (P, 4), n (P, 3, 3), elen (P, 3), det, rmin, rmax (P,), pos (P, 3, 3) (A, B, C
    as drawn: B and C swapped where flipped), key (P,); ``keep (n,)`` bool; ``flipped (n,)`` bool (B
    and C swapped). ``threads``: worker threads (default :data:`SETUP_THREADS`; the results do not
    depend on it).
    """
    A, B, C = (np.asarray(x, dtype=np.float64).reshape(-1, 3) for x in (A, B, C))
    n = len(A)
    fields, kept, _, flipped = _setup_mesh(np.concatenate([A, B, C]), np.arange(3 * n).reshape(3, n).T,
                                           cull_back=cull_back, sort=False, threads=threads)
    keep = np.zeros(n, bool)
    keep[kept] = True
    return fields, keep, flipped




def _take_rows(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``a[idx]`` for ``a (V, k)`` and ``idx (P, 3) int``: ``(P, 3, k)`` (one take, faster than fancy indexing)."""
    return np.take(a, idx.reshape(-1), axis=0).reshape(*idx.shape, a.shape[1])


def _face_normals(pos):
    return _cross(pos[:, 1] - pos[:, 0], pos[:, 2] - pos[:, 0])


def _tangents(pos, uv):
    e1, e2 = pos[:, 1] - pos[:, 0], pos[:, 2] - pos[:, 0]
    d1, d2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    den = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    inv = np.where(np.abs(den) > 1e-20, 1.0 / np.where(den == 0, 1.0, den), 0.0)[:, None]
    pu = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * inv
    pv = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * inv
    return np.stack([pu, pv], axis=1)


def build_primitives(scene, eye, *, cull_back="auto", by_kind: bool = False,
                     sort_sprites: bool = True) -> Primitives:
    """All primitives of ``scene`` seen from ``eye (3,)`` world metres, sorted front to back
    (``by_kind``: by kind first — triangles, lines, particles — then front to back; the depth and
    sum modes use this order so that the GL path can loop over each kind separately).
    ``sort_sprites`` False (with ``by_kind``): the lines and the particles stay in the scene's order, not
    sorted: the GL depth mode, whose result depends on the order only where two fragments tie exactly
    in depth (as its GPU triangle setup keeps the faces' order); 50k particles' sort and permutation
    were ~10 ms a frame.

    Flat and Gouraud materials are lit here (per face / per vertex, numpy :func:`toolkit.shading.shade`);
    Phong materials get the ``FLAG_NORMAL`` flag and are lit per pixel. Unlit materials carry no normals.
    ``cull_back`` (:data:`toolkit.raster.topology.CULL_MODES`): "auto" culls only the back faces no
    ray from the eye can reach first (:func:`toolkit.raster.topology.auto_cull`, per mesh).
    """
    check_cull(cull_back)
    eye = np.asarray(eye, dtype=np.float64).reshape(3)
    parts = []
    mats = scene.materials
    for mesh in scene.meshes:
        if len(mesh.faces) == 0:
            continue
        mat = mats[mesh.material]
        f = mesh.faces
        # sorted front to back by centroid distance, ties in the mesh's face order, after culling; the
        # vertices are moved to the eye's frame in float64 first (V - eye), before any float32
        cull = mesh_auto_cull(mesh, eye) if isinstance(cull_back, str) else cull_back
        fields, kept_idx, fk, flipped = _setup_mesh(mesh.vertices, f, eye=eye, cull_back=cull, sort=True)
        P = len(kept_idx)
        if P == 0:
            continue
        flipped_k = flipped[kept_idx]
        row = _empty(P, kind=np.full(P, TRI, np.int64), material=np.full(P, mesh.material, np.int64),
                     soft=_soft_bits(mesh_topology(mesh)[2], kept_idx, flipped_k, len(f)), **fields)
        base = np.asarray(mat.color, dtype=np.float64)
        if mesh.colors is not None:
            col = _take_rows(mesh.colors, fk)
            col *= base
        else:
            col = np.broadcast_to(base, (P, 3, 3)).copy()  # white vertices: 1 * base
        flags = 0
        if mat.shading != "unlit":
            world = _take_rows(mesh.vertices, fk)
            fn = _face_normals(world)
            vn = _take_rows(mesh.normals, fk) if mesh.normals is not None else np.repeat(fn[:, None], 3, 1)
            if mat.shading == "flat":
                cen = world.mean(axis=1)
                lit = shade(col.mean(axis=1), fn, cen, eye, mat, scene.lights, scene.ambient)
                col = np.repeat(lit[:, None], 3, axis=1)
            elif mat.shading == "gouraud":
                lit = shade(col.reshape(-1, 3), vn.reshape(-1, 3), world.reshape(-1, 3), eye, mat,
                            scene.lights, scene.ambient)
                col = lit.reshape(P, 3, 3)
            else:
                flags |= FLAG_NORMAL
                row["normal"] = vn
        if mesh.uvs is not None and (mat.texture is not None or mat.bump is not None):
            row["uv"] = _take_rows(mesh.uvs, fk)
            if mat.texture is not None:
                flags |= FLAG_TEXTURE
            if mat.bump is not None and flags & FLAG_NORMAL:
                flags |= FLAG_BUMP
                row["tangent"] = _tangents(world, row["uv"])  # FLAG_NORMAL: lit, world is set
        row["color"] = col
        row["flags"][:] = flags
        parts.append(Primitives(**row))
    from toolkit.raster.sprites import _setup_lines, _setup_particles  # sprites imports this module

    sort_sprites = sort_sprites or not by_kind
    for lines in scene.lines:
        parts.append(_setup_lines(lines, eye, sort=sort_sprites))
    for parts_ in scene.particles:
        parts.append(_setup_particles(parts_, eye, mats[parts_.material], sort=sort_sprites))
    parts = [p for p in parts if len(p)]
    if not parts:
        return Primitives(**_empty(0))
    if by_kind:
        # the parts come in kind order (meshes, lines, particles), each of one kind: sorting every kind's
        # parts by key on their own and concatenating them is lexsort((key, kind)) of the whole (both are
        # stable), without gathering every record through one permutation (60k lines and particles: a
        # third of a second of fresh-array page faults a frame on the benchmark VM). The line and
        # particle parts arrive sorted (_setup_lines, _setup_particles)
        groups = []
        for kind in (TRI, LINE, PARTICLE):
            same = [p for p in parts if p.kind[0] == kind]
            if not same:
                continue
            g = same[0] if len(same) == 1 else Primitives.concat(same)
            if (kind == TRI or sort_sprites) and not np.all(g.key[1:] >= g.key[:-1]):
                g = g.take(np.argsort(g.key, kind="stable"))
            groups.append(g)
        return groups[0] if len(groups) == 1 else JoinedPrimitives(groups)
    prims = parts[0] if len(parts) == 1 else Primitives.concat(parts)
    if len(parts) == 1 and np.all(prims.key[1:] >= prims.key[:-1]):
        return prims
    return prims.take(np.argsort(prims.key, kind="stable"))
