"""Test maps (tiny local models, not the projection package) and ray-cast references."""

from __future__ import annotations

import numpy as np
import pytest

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


@pytest.fixture
def fisheye():
    def make(size=(64, 48), fov_deg=180.0, rot=WORLD_FROM_CAM_X):
        return MapMaker(fisheye_dirs, size, fov_deg=fov_deg, rot=rot)
    return make


@pytest.fixture
def rectilinear():
    def make(size=(64, 48), fov_deg=90.0, rot=WORLD_FROM_CAM_X):
        return MapMaker(rectilinear_dirs, size, fov_deg=fov_deg, rot=rot)
    return make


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


@pytest.fixture
def ray_cast():
    return raycast


@pytest.fixture
def ss_coverage():
    return supersampled_coverage
