"""General ray casting: Open3D ``RaycastingScene`` (Embree) for meshes, plus the multi-bounce tracer.

A :class:`TraceScene` holds *surfaces* (what the audience sees) and *mirrors* (what rays bounce
off). Analytic shapes (``toolkit.bake.shapes``) are intersected exactly in float64; triangle meshes
go through Open3D (float32 BVH traversal) and the hit distance is then refined in float64 against the
hit triangle's plane, so mesh and analytic hits are both exact to ~1e-9 m.

:func:`trace` follows each ray from the projector through up to ``max_bounces`` mirror reflections to
the first surface it lights, and returns per-ray results with a status code (``STATUS_*``); every
masked ray holds zeros, never NaN.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from toolkit.bake.mirror import GRAZE_COS, normalize, reflect, row_dot
from toolkit.bake.shapes import T_MIN, ShapeHit
from toolkit.errors import BackendUnavailable

# Per-ray status codes (surface_id.exr "status" channel).
STATUS_HIT = 0          # lights a surface on its lit side
STATUS_MISS = 1         # leaves the venue
STATUS_GRAZE = 2        # incidence cosine < GRAZE_COS on the surface or the mirror
STATUS_OUTSIDE_CAP = 3  # hits a mirror outside its usable cap
STATUS_BACKFACE = 4     # hits the back (unlit) side of a surface or a mirror
STATUS_LENS = 5         # the lens model has no ray for this pixel (outside the image circle)
STATUS_NO_MIRROR = 6    # a projector that throws through a mirror, but this ray never reaches it
STATUS_BOUNCES = 7      # still bouncing after max_bounces
STATUS_NAMES = {
    STATUS_HIT: "hit", STATUS_MISS: "miss", STATUS_GRAZE: "graze", STATUS_OUTSIDE_CAP: "outside-cap",
    STATUS_BACKFACE: "backface", STATUS_LENS: "lens", STATUS_NO_MIRROR: "no-mirror",
    STATUS_BOUNCES: "bounces",
}

_EPS_PUSH = 1e-5  # metres: Open3D rays start this far along the ray (then t is corrected)


def _open3d():
    try:
        import open3d as o3d
    except ImportError as exc:  # pragma: no cover - open3d is a hard dependency
        raise BackendUnavailable(f"open3d is not installed ({exc}); run 'make setup'") from exc
    return o3d


def _commit(scene) -> None:
    """Make Open3D build (commit) the Embree scene now, with one ray: it does so on the first cast,
    unguarded, and the bake's threads may cast into one scene at once."""
    o3d = _open3d()
    scene.cast_rays(o3d.core.Tensor(np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]], dtype=np.float32)))


@dataclass
class MeshShape:
    """A triangle mesh intersected through Open3D (Embree); optionally a mirror.

    Parameters
    ----------
    vertices : (v, 3) float64, metres (world frame)
    faces : (f, 3) int
        Counter-clockwise seen from the lit side (face normals point to the audience / out of the
        mirror).
    vertex_normals : (v, 3) float64, optional
        Shading normals interpolated at the hit (used for mirror reflection); default: area-weighted
        face normals.
    """

    vertices: np.ndarray
    faces: np.ndarray
    name: str = "mesh"
    vertex_normals: np.ndarray | None = None
    _scene: object = field(default=None, init=False, repr=False)

    def __post_init__(self):
        self.vertices = np.asarray(self.vertices, dtype=np.float64)
        self.faces = np.asarray(self.faces, dtype=np.int64)
        v0, v1, v2 = (self.vertices[self.faces[:, k]] for k in range(3))
        cross = np.cross(v1 - v0, v2 - v0)
        self.face_normals = normalize(cross)
        if self.vertex_normals is None:
            vn = np.zeros_like(self.vertices)
            for k in range(3):
                np.add.at(vn, self.faces[:, k], cross)
            self.vertex_normals = normalize(vn)
        else:
            self.vertex_normals = normalize(np.asarray(self.vertex_normals, dtype=np.float64))

    @classmethod
    def from_trimesh(cls, mesh, name: str = "mesh", smooth: bool = True) -> "MeshShape":
        vn = np.asarray(mesh.vertex_normals, dtype=np.float64) if smooth else None
        return cls(np.asarray(mesh.vertices), np.asarray(mesh.faces), name=name, vertex_normals=vn)

    def _raycasting_scene(self):
        if self._scene is None:
            o3d = _open3d()
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(
                o3d.core.Tensor(self.vertices.astype(np.float32)),
                o3d.core.Tensor(self.faces.astype(np.uint32)),
            )
            _commit(scene)
            self._scene = scene
        return self._scene

    def cast(self, origins: np.ndarray, dirs: np.ndarray):
        """Raw Open3D hits refined in float64: ``(t, face_index, uv, hit)``."""
        o3d = _open3d()
        start = origins + _EPS_PUSH * dirs
        rays = np.concatenate([start, dirs], axis=1).astype(np.float32)
        ans = self._raycasting_scene().cast_rays(o3d.core.Tensor(rays))
        t32 = ans["t_hit"].numpy().astype(np.float64)
        prim = ans["primitive_ids"].numpy().astype(np.int64)
        uv = ans["primitive_uvs"].numpy().astype(np.float64)
        hit = np.isfinite(t32) & (prim >= 0) & (prim < self.faces.shape[0])
        face = np.where(hit, prim, 0)
        # refine against the triangle's plane in float64
        fn = self.face_normals[face]
        v0 = self.vertices[self.faces[face, 0]]
        denom = row_dot(dirs, fn)
        ok = np.abs(denom) > 1e-15
        t = np.where(ok, row_dot(v0 - origins, fn) / np.where(ok, denom, 1.0), t32 + _EPS_PUSH)
        hit &= t > T_MIN
        t = np.where(hit, t, np.inf)
        return t, face, uv, hit

    def intersect(self, origins: np.ndarray, dirs: np.ndarray) -> ShapeHit:
        t, face, _uv, hit = self.cast(origins, dirs)
        return ShapeHit(t, np.where(hit[:, None], self.face_normals[face], 0.0), hit)

    def shading_normals(self, origins: np.ndarray, dirs: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Interpolated vertex normals at the hits ``origins + t dirs`` (re-cast to get the face)."""
        _t, face, uv, hit = self.cast(origins, dirs)
        i0, i1, i2 = (self.faces[face, k] for k in range(3))
        w1, w2 = uv[:, 0], uv[:, 1]
        w0 = 1.0 - w1 - w2
        vn = self.vertex_normals
        nrm = normalize(w0[:, None] * vn[i0] + w1[:, None] * vn[i1] + w2[:, None] * vn[i2])
        return np.where(hit[:, None], nrm, 0.0)


@dataclass
class MeshMirror(MeshShape):
    """A mirror given as a mesh: the whole mesh is usable; reflection uses interpolated normals."""

    name: str = "mirror"

    def usable(self, points: np.ndarray, shading_normals=None) -> np.ndarray:
        return np.ones(points.shape[0], dtype=bool)


@dataclass
class TraceScene:
    """What rays can meet: surfaces (indexed as in the venue) and mirrors."""

    surfaces: list = field(default_factory=list)
    mirrors: list = field(default_factory=list)
    _groups: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def prepare(self) -> "TraceScene":
        """Build now what a first :func:`trace` builds on demand (the joint mesh group, or each
        mesh's own Embree scene), so that traces on several threads share it instead of racing."""
        shapes = list(self.surfaces) + list(self.mirrors)
        if shapes and self.mesh_group(shapes) is None:
            for x in shapes:
                if isinstance(x, MeshShape):
                    x._raycasting_scene()
        return self

    def mesh_group(self, shapes) -> "MeshGroup | None":
        """The :class:`MeshGroup` of the mesh shapes among ``shapes`` (built once per shape list)."""
        key = tuple(id(x) for x in shapes)
        if key not in self._groups:
            meshes = [(k, x) for k, x in enumerate(shapes) if isinstance(x, MeshShape)]
            self._groups[key] = MeshGroup(meshes) if meshes else None
        return self._groups[key]


class MeshGroup:
    """Every mesh shape of a shape list in one Open3D scene: one Embree cast per bounce for all rays
    and all meshes (instead of one per mesh, plus a re-cast for a mesh mirror's shading normals).

    Parameters
    ----------
    meshes : list of (shape index, MeshShape)
    """

    def __init__(self, meshes):
        o3d = _open3d()
        self.shape_index = np.array([k for k, _ in meshes], dtype=np.int64)
        scene = o3d.t.geometry.RaycastingScene()
        face_off, vert_off = [0], [0]
        for _k, m in meshes:
            scene.add_triangles(o3d.core.Tensor(m.vertices.astype(np.float32)),
                                o3d.core.Tensor(m.faces.astype(np.uint32)))
            face_off.append(face_off[-1] + m.faces.shape[0])
            vert_off.append(vert_off[-1] + m.vertices.shape[0])
        _commit(scene)
        self.scene = scene
        self.face_offset = np.array(face_off[:-1], dtype=np.int64)
        self.n_faces = np.array([m.faces.shape[0] for _k, m in meshes], dtype=np.int64)
        self.faces = np.concatenate([m.faces + vo for (_k, m), vo in zip(meshes, vert_off)], axis=0)
        self.vertices = np.concatenate([m.vertices for _k, m in meshes], axis=0)
        self.face_normals = np.concatenate([m.face_normals for _k, m in meshes], axis=0)
        self.vertex_normals = np.concatenate([m.vertex_normals for _k, m in meshes], axis=0)
        self.v0 = self.vertices[self.faces[:, 0]]
        self.cast_s = 0.0  # seconds spent in Open3D's cast_rays, summed over calls (and threads)
        self._lock = threading.Lock()

    def cast(self, origins: np.ndarray, dirs: np.ndarray):
        """Nearest mesh hit of every ray, refined in float64 as :meth:`MeshShape.cast` does.

        Returns
        -------
        t : (n,) float64 (inf where no hit); k : (n,) int64 shape index (-1); normal : (n, 3) face
        normal (0); face : (n,) int64 index into the group's faces; uv : (n, 2) float64 barycentrics; hit
        """
        n = origins.shape[0]
        *first, rejected, t_abs = self._cast(origins, dirs, np.full(n, _EPS_PUSH))
        t, k, fn, face, uv, hit = first
        # a nearest hit rejected after refinement (t <= T_MIN: the mesh a ray just left) hides nothing:
        # cast those rays again past it, as a cast per mesh would have found the next mesh behind it
        todo = np.flatnonzero(rejected)  # indices into all rays
        push = t_abs[todo] + _EPS_PUSH
        for _retry in range(2):
            if todo.size == 0:
                break
            *part, rejected, t_abs = self._cast(origins[todo], dirs[todo], push)
            for full, p in zip((t, k, fn, face, uv, hit), part):
                full[todo] = p
            todo, push = todo[rejected], t_abs[rejected] + _EPS_PUSH
        return t, k, fn, face, uv, hit

    def _cast(self, origins, dirs, push):
        o3d = _open3d()
        start = origins + push[:, None] * dirs
        rays = np.concatenate([start, dirs], axis=1).astype(np.float32)
        t0 = time.perf_counter()
        ans = self.scene.cast_rays(o3d.core.Tensor(rays))
        with self._lock:
            self.cast_s += time.perf_counter() - t0  # Embree's own share (the benchmark reports it)
        t32 = ans["t_hit"].numpy().astype(np.float64)
        geom = ans["geometry_ids"].numpy().astype(np.int64)
        prim = ans["primitive_ids"].numpy().astype(np.int64)
        uv = ans["primitive_uvs"].numpy().astype(np.float64)
        ok_geom = (geom >= 0) & (geom < self.shape_index.size)
        g = np.where(ok_geom, geom, 0)
        found = np.isfinite(t32) & ok_geom & (prim >= 0) & (prim < self.n_faces[g])
        face = np.where(found, self.face_offset[g] + prim, 0)
        fn = self.face_normals[face]
        denom = row_dot(dirs, fn)
        ok = np.abs(denom) > 1e-15
        t = np.where(ok, row_dot(self.v0[face] - origins, fn) / np.where(ok, denom, 1.0), t32 + push)
        hit = found & (t > T_MIN)
        # (no state on self: bakes of two chunks may cast into one group from two threads)
        return (np.where(hit, t, np.inf), np.where(hit, self.shape_index[g], -1), np.where(hit[:, None], fn, 0.0),
                face, uv, hit, found & ~hit, np.where(found, t32 + push, 0.0))

    def shading_normals(self, face: np.ndarray, uv: np.ndarray) -> np.ndarray:
        """Interpolated vertex normals at the hits ``(face, uv)`` of :meth:`cast`."""
        i0, i1, i2 = (self.faces[face, j] for j in range(3))
        w1, w2 = uv[:, 0], uv[:, 1]
        vn = self.vertex_normals
        return normalize((1.0 - w1 - w2)[:, None] * vn[i0] + w1[:, None] * vn[i1] + w2[:, None] * vn[i2])


class TraceResult(NamedTuple):
    """Per-ray results of :func:`trace` for ``n`` rays (zeros where ``status != STATUS_HIT``).

    status : (n,) int8, ``STATUS_*``
    position : (n, 3) float64 surface point S, metres, world frame
    normal : (n, 3) float64 lit-side surface normal at S
    surface_index : (n,) int32 index into ``scene.surfaces`` (-1 where not a hit)
    path_length : (n,) float64 total distance origin -> mirror(s) -> S, metres
    cos_incidence : (n,) float64 cosine between the arriving ray and the surface normal
    mirror_point, mirror_normal : (n, 3) float64 first mirror bounce (zeros where none)
    mirror_ok : (n,) bool the first mirror bounce is in the usable part
    bounces : (n,) int8 number of mirror reflections
    """

    status: np.ndarray
    position: np.ndarray
    normal: np.ndarray
    surface_index: np.ndarray
    path_length: np.ndarray
    cos_incidence: np.ndarray
    mirror_point: np.ndarray
    mirror_normal: np.ndarray
    mirror_ok: np.ndarray
    bounces: np.ndarray


def _nearest(shapes, o, d, group=None):
    """Nearest hit over ``shapes``; the mesh shapes go through ``group`` (one cast) when given.

    Returns ``t, k, normal`` and, for mesh hits, ``face, uv`` into ``group`` (None without a group).
    """
    n = o.shape[0]
    best_t = np.full(n, np.inf)
    best_k = np.full(n, -1, dtype=np.int64)
    best_n = np.zeros((n, 3))
    face = uv = None
    if group is not None:
        best_t, best_k, best_n, face, uv, _hit = group.cast(o, d)
    for k, shape in enumerate(shapes):
        if group is not None and isinstance(shape, MeshShape):
            continue
        h = shape.intersect(o, d)
        closer = h.hit & (h.t < best_t)
        best_t = np.where(closer, h.t, best_t)
        best_k = np.where(closer, k, best_k)
        best_n = np.where(closer[:, None], h.normal, best_n)
    return best_t, best_k, best_n, face, uv


def first_hit(scene: TraceScene, origins, dirs, *, mirrors: bool = False):
    """The nearest surface along each ray (no bounce): the public occlusion / visibility query.

    Parameters
    ----------
    scene : TraceScene
    origins, dirs : (n, 3) float64
        World-frame ray origins (metres) and directions (normalized here).
    mirrors : bool
        Also test the scene's mirrors (indices ``len(scene.surfaces)`` and up).

    Returns
    -------
    t : (n,) float64 metres (inf where nothing is hit); index : (n,) int64 (-1 where nothing is
    hit); normal : (n, 3) float64, the hit side's normal (0 where nothing is hit)
    """
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    d = normalize(np.asarray(dirs, dtype=np.float64).reshape(-1, 3))
    shapes = list(scene.surfaces) + (list(scene.mirrors) if mirrors else [])
    t, k, nrm, _face, _uv = _nearest(shapes, np.ascontiguousarray(o), np.ascontiguousarray(d),
                                     scene.mesh_group(shapes))
    return t, k, nrm


def occluded(scene: TraceScene, eye, points) -> np.ndarray:
    """True where the segment ``eye -> point`` meets a surface before the point (the viewer cannot see it).

    Parameters
    ----------
    scene : TraceScene (its surfaces; build it with ``with_mirrors=False`` to ignore mirrors)
    eye : (3,) float64 metres
    points : (n, 3) float64 metres, on the surfaces

    Returns
    -------
    (n,) bool. A hit counts only if nearer than the point by ``max(1e-6 m, 1e-7 |point - eye|)``,
    so a point never hides itself.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if pts.shape[0] == 0 or not scene.surfaces:
        return np.zeros(pts.shape[0], dtype=bool)
    e = np.asarray(eye, dtype=np.float64).reshape(3)
    rel = pts - e
    dist = np.linalg.norm(rel, axis=-1)
    t, k, _ = first_hit(scene, np.broadcast_to(e, pts.shape).copy(), rel)
    return (k >= 0) & (t < dist - np.maximum(1e-6, 1e-7 * dist))


def trace(scene: TraceScene, origins, dirs, *, max_bounces: int = 4, require_mirror: bool = False,
          valid=None) -> TraceResult:
    """Follow rays through mirror reflections to the first lit surface.

    Parameters
    ----------
    scene : TraceScene
    origins, dirs : (n, 3) float64
        World-frame ray origins (metres) and directions (normalized here).
    max_bounces : int
        Mirror reflections allowed before a ray is given up (STATUS_BOUNCES).
    require_mirror : bool
        The projector throws through a mirror: rays that light a surface without any mirror
        bounce are masked (STATUS_NO_MIRROR).
    valid : (n,) bool, optional
        Rays the lens produced; the others get STATUS_LENS.
    """
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 3).copy()
    d = normalize(np.asarray(dirs, dtype=np.float64).reshape(-1, 3)).copy()
    n = o.shape[0]
    status = np.full(n, STATUS_MISS, dtype=np.int8)
    pos = np.zeros((n, 3))
    nrm = np.zeros((n, 3))
    sid = np.full(n, -1, dtype=np.int32)
    path = np.zeros(n)
    cos_i = np.zeros(n)
    m_pt = np.zeros((n, 3))
    m_n = np.zeros((n, 3))
    m_ok = np.zeros(n, dtype=bool)
    bounces = np.zeros(n, dtype=np.int8)

    active = np.ones(n, dtype=bool)
    if valid is not None:
        v = np.asarray(valid, dtype=bool).reshape(-1)
        status[~v] = STATUS_LENS
        active &= v
    shapes = list(scene.surfaces) + list(scene.mirrors)
    group = scene.mesh_group(shapes) if shapes else None
    n_surf = len(scene.surfaces)
    for bounce in range(max_bounces + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0 or not shapes:
            break
        oa, da = o[idx], d[idx]
        t, k, ln, face, uv = _nearest(shapes, oa, da, group)
        miss = k < 0
        status[idx[miss]] = STATUS_MISS
        cos_a = -row_dot(da, ln)
        p = oa + np.where(np.isfinite(t), t, 0.0)[:, None] * da
        tt = np.where(np.isfinite(t), t, 0.0)
        back = ~miss & (cos_a < 0.0)
        graze = ~miss & ~back & (cos_a < GRAZE_COS)
        status[idx[back]] = STATUS_BACKFACE
        status[idx[graze]] = STATUS_GRAZE
        good = ~miss & ~back & ~graze
        is_surf = good & (k < n_surf)
        is_mirr = good & (k >= n_surf)
        # --- surfaces: done
        si = idx[is_surf]
        if require_mirror:
            direct = is_surf & (bounces[idx] == 0)
            status[idx[direct]] = STATUS_NO_MIRROR
            is_surf = is_surf & ~direct
            si = idx[is_surf]
        status[si] = STATUS_HIT
        pos[si] = p[is_surf]
        nrm[si] = ln[is_surf]
        sid[si] = k[is_surf]
        path[si] += tt[is_surf]
        cos_i[si] = cos_a[is_surf]
        # --- mirrors: reflect and continue
        mi_local = np.flatnonzero(is_mirr)
        still = np.zeros(n, dtype=bool)
        for j in np.unique(k[mi_local]):
            sel = mi_local[k[mi_local] == j]
            mirror = shapes[j]
            gi = idx[sel]
            pts = p[sel]
            if group is not None and isinstance(mirror, MeshShape):
                sn = group.shading_normals(face[sel], uv[sel])  # from this bounce's cast: no re-cast
                sn = np.where((row_dot(sn, ln[sel]) > 0.0)[:, None], sn, ln[sel])
            elif hasattr(mirror, "shading_normals"):
                sn = mirror.shading_normals(oa[sel], da[sel], t[sel])
                # the shading normal must stay on the mirror's front side
                sn = np.where((row_dot(sn, ln[sel]) > 0.0)[:, None], sn, ln[sel])
            else:
                sn = ln[sel]
            ok = mirror.usable(pts, sn)
            first = bounces[gi] == 0
            m_pt[gi[first]] = pts[first]
            m_n[gi[first]] = sn[first]
            m_ok[gi[first]] = ok[first]
            status[gi[~ok]] = STATUS_OUTSIDE_CAP
            go = gi[ok]
            path[go] += tt[sel][ok]
            o[go] = pts[ok]
            d[go] = reflect(da[sel][ok], sn[ok])
            bounces[go] += 1
            still[go] = True
        active = still
        if bounce == max_bounces:
            status[np.flatnonzero(active)] = STATUS_BOUNCES
    hit = status == STATUS_HIT
    z3 = np.zeros((n, 3))
    return TraceResult(
        status=status,
        position=np.where(hit[:, None], pos, z3),
        normal=np.where(hit[:, None], nrm, z3),
        surface_index=np.where(hit, sid, -1).astype(np.int32),
        path_length=np.where(hit, path, 0.0),
        cos_incidence=np.where(hit, cos_i, 0.0),
        mirror_point=m_pt,
        mirror_normal=m_n,
        mirror_ok=m_ok,
        bounces=bounces,
    )
