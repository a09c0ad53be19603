"""Test maps (tiny local models, not the projection package) and ray-cast references for tests/raster."""

from __future__ import annotations

import numpy as np

# camera frame (OpenCV: +X right, +Y down, +Z forward) -> world (+Z up), looking along world +X
WORLD_FROM_CAM_X = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def _st(size, n=1):
    W, H = size
    k = (np.arange(n) + 0.5) / n
    s = (np.arange(W)[:, None] + k[None, :]).ravel() / W
    t = (np.arange(H)[:, None] + k[None, :]).ravel() / H
    return np.meshgrid(s, t)  # (H*n, W*n)


def fisheye_dirs(s, t, size, fov_deg=180.0, rot=WORLD_FROM_CAM_X):
    """Equidistant fisheye, horizontal angle of view: theta = R fov/2."""
    W, H = size
    a = W / H
    fx, fy = 2 * s - 1, (2 * t - 1) / a
    R = np.hypot(fx, fy)
    th = R * np.radians(fov_deg) / 2
    safe = np.where(R > 0, R, 1.0)
    sr = np.where(R > 0, np.sin(th) / safe, 1.0)
    d = np.stack([fx * sr, fy * sr, np.cos(th)], -1)
    valid = R <= 1.0
    d = d @ rot.T
    return np.where(valid[..., None], d, 0.0), valid


def rectilinear_dirs(s, t, size, fov_deg=90.0, rot=WORLD_FROM_CAM_X):
    W, H = size
    a = W / H
    fx, fy = 2 * s - 1, (2 * t - 1) / a
    d = np.stack([fx, fy, np.full_like(fx, 1.0 / np.tan(np.radians(fov_deg) / 2))], -1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return d @ rot.T, np.ones(fx.shape, bool)


class MapMaker:
    def __init__(self, fn, size, **kw):
        self.fn, self.size, self.kw = fn, size, kw

    def map(self):
        s, t = _st(self.size)
        return self.fn(s, t, self.size, **self.kw)

    def supersampled(self, n=16):
        s, t = _st(self.size, n)
        return self.fn(s, t, self.size, **self.kw)


def raycast(vertices, faces, eye, dirs):
    """Open3D ray casting from ``eye`` along ``dirs (..., 3)``: ``(hit (...), t (...))``."""
    import open3d as o3d

    sc = o3d.t.geometry.RaycastingScene()
    sc.add_triangles(o3d.core.Tensor((np.asarray(vertices) - eye).astype(np.float32)),
                     o3d.core.Tensor(np.asarray(faces).astype(np.uint32)))
    d = dirs.reshape(-1, 3).astype(np.float32)
    rays = np.concatenate([np.zeros_like(d), d], axis=1)
    ans = sc.cast_rays(o3d.core.Tensor(rays))
    t = ans["t_hit"].numpy().reshape(dirs.shape[:-1]).astype(np.float64)
    hit = np.isfinite(t)
    return hit, np.where(hit, t, 0.0)


def supersampled_coverage(mm: MapMaker, vertices, faces, eye, n=16):
    d, v = mm.supersampled(n)
    hit, _ = raycast(vertices, faces, eye, d)
    hit &= v
    W, H = mm.size
    return hit.reshape(H, n, W, n).mean(axis=(1, 3))


def equirect_dirs(s, t, size, rot=None):
    """360 x 180 equirectangular map, world frame: s -> azimuth (from +X towards +Y), t -> polar angle from +Z."""
    az = (2 * s - 1) * np.pi
    pol = t * np.pi
    d = np.stack([np.sin(pol) * np.cos(az), np.sin(pol) * np.sin(az), np.cos(pol)], -1)
    return d, np.ones(s.shape, bool)


def icosphere(subdivisions=5, radius=5.0, center=(0.3, -0.2, 0.1)):
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.asarray(m.vertices) + np.asarray(center), np.asarray(m.faces)


def random_sphere(n_points, rng, radius=4.0, center=(0.2, 0.1, -0.3)):
    from scipy.spatial import ConvexHull

    p = rng.normal(size=(n_points, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    hull = ConvexHull(p)
    return p * radius + np.asarray(center), hull.simplices


def analytic_coverage(mm: MapMaker, vertices, faces, eye, n=8):
    """Supersampled coverage by the exact float64 half-space test of each triangle (independent of
    the rasterizer's code; used where float32 ray casting fails, e.g. a vertex 1e-9 m from the eye)."""
    d, v = mm.supersampled(n)
    cov = np.zeros(d.shape[:-1], bool)
    for f in np.asarray(faces):
        A, B, C = np.asarray(vertices, dtype=np.float64)[f] - eye
        s = np.sign(A @ np.cross(B, C))
        ins = np.ones(d.shape[:-1], bool)
        for a, b in ((A, B), (B, C), (C, A)):
            ins &= s * (d @ np.cross(a, b)) > 0
        cov |= ins
    cov &= v
    W, H = mm.size
    return cov.reshape(H, n, W, n).mean(axis=(1, 3))


def same_winner(r, g, ref):
    """Per pixel: the GL frame's winning record (rasterizer ``r``, result ``g``) and the reference's are
    the same primitive. In the depth mode the GL records are in another order than the reference's
    primitives (the triangles set up on the GPU in face order, the lines and particles in the scene's
    order): they are compared by their eye-relative corners A and B (rows 6-7, float32 of the same
    float64; a particle's centre)."""
    from toolkit.raster.gl_raster import PRIM_NQ, pack_primitives

    grec = np.frombuffer(r._bufs["prims"].read(), np.float32).reshape(-1, PRIM_NQ, 4)
    rrec = pack_primitives(ref.prims)
    a = grec[np.maximum(g.prim_id, 0)][..., 6:8, :3]
    b = rrec[np.maximum(ref.prim_id, 0)][..., 6:8, :3]
    none_g, none_r = g.prim_id < 0, ref.prim_id < 0
    return np.where(none_g | none_r, none_g & none_r, np.all(a == b, axis=(-1, -2)))
