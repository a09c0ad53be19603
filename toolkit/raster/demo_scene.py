"""The built-in procedural demo scene (``builtin:demo``): every primitive, shading model and light kind.

Around a viewer near ``(0, 0, 1.2)`` (world +Z up, metres):

- a ground grid (vertex colours, Gouraud / Lambert) and an overhead dome of quads (unlit, vertex colours);
- a checker-textured cube (flat shading, Phong reflection), a bump-mapped sphere (Phong shading,
  Blinn-Phong), a torus (Phong shading, Phong reflection);
- line segments: a horizon ring and axis lines (smooth, 1.5 px);
- particles: a ring of textured sphere sprites;
- lights: point, directional and spot.
"""

from __future__ import annotations

import numpy as np

from toolkit.raster.scene import Light, Lines, Material, Mesh, Particles, Scene


def _grid(n: int, size: float, z: float):
    x = np.linspace(-size, size, n + 1)
    X, Y = np.meshgrid(x, x)
    V = np.stack([X, Y, np.full_like(X, z)], -1).reshape(-1, 3)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    F = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    uv = np.stack([(X + size) / (2 * size), (Y + size) / (2 * size)], -1).reshape(-1, 2)
    return V, F, uv


def _uv_sphere(n_lat: int, n_lon: int, radius: float, center):
    th = np.linspace(0, np.pi, n_lat + 1)
    ph = np.linspace(0, 2 * np.pi, n_lon + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    N = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3)
    V = N * radius + np.asarray(center, dtype=np.float64)
    idx = np.arange((n_lat + 1) * (n_lon + 1)).reshape(n_lat + 1, n_lon + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    F = np.concatenate([np.stack([a, d, b], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    uv = np.stack([P / (2 * np.pi), 1 - T / np.pi], -1).reshape(-1, 2)
    return V, F, N, uv


def _torus(n_u: int, n_v: int, R: float, r: float, center):
    u = np.linspace(0, 2 * np.pi, n_u + 1)
    v = np.linspace(0, 2 * np.pi, n_v + 1)
    U, W = np.meshgrid(u, v, indexing="ij")
    N = np.stack([np.cos(W) * np.cos(U), np.cos(W) * np.sin(U), np.sin(W)], -1)
    C = np.stack([R * np.cos(U), R * np.sin(U), np.zeros_like(U)], -1)
    V = (C + r * N).reshape(-1, 3) + np.asarray(center, dtype=np.float64)
    idx = np.arange((n_u + 1) * (n_v + 1)).reshape(n_u + 1, n_v + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    F = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    return V, F, N.reshape(-1, 3)


def _cube(size: float, center):
    s = size / 2
    faces = []
    uvs = []
    verts = []
    for axis in range(3):
        for sign in (-1, 1):
            u_ax, v_ax = [(1, 2), (2, 0), (0, 1)][axis]
            q = np.zeros((4, 3))
            q[:, axis] = sign * s
            for k, (a, b) in enumerate(((-1, -1), (1, -1), (1, 1), (-1, 1))):
                q[k, u_ax], q[k, v_ax] = a * s, b * s
            base = len(verts) * 4
            verts.append(q)
            uvs.append(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64))
            faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return np.concatenate(verts) + np.asarray(center, dtype=np.float64), np.array(faces), np.concatenate(uvs)


def checker(n: int = 64, squares: int = 8, a=(0.95, 0.95, 0.9), b=(0.15, 0.2, 0.6)) -> np.ndarray:
    """``(n, n, 3)`` checkerboard texture."""
    i = (np.arange(n) * squares // n)
    m = (i[:, None] + i[None, :]) % 2 == 0
    return np.where(m[..., None], np.asarray(a), np.asarray(b))


def demo_scene(detail: int = 1) -> Scene:
    """The demo scene; ``detail`` scales the tessellation (about 6k triangles at 1)."""
    mats = [
        Material(color=(1, 1, 1), shading="unlit"),                                                  # 0 dome
        Material(color=(1, 1, 1), shading="gouraud", reflection="lambert", ka=(1, 1, 1), kd=(0.9, 0.9, 0.9)),  # 1 ground
        Material(color=(1, 1, 1), shading="flat", reflection="phong", ks=(0.3, 0.3, 0.3), shininess=16,
                 texture=checker()),                                                                 # 2 cube
        Material(color=(0.9, 0.4, 0.2), shading="phong", reflection="blinn", ks=(0.6, 0.6, 0.6), shininess=48,
                 bump=0.02 * np.sin(np.linspace(0, 16 * np.pi, 64))[None, :] * np.ones((64, 1)), bump_scale=1.0),  # 3
        Material(color=(0.2, 0.8, 0.4), shading="phong", reflection="phong", ks=(0.5, 0.5, 0.5), shininess=24),   # 4
        Material(color=(1, 1, 1), shading="unlit", texture=checker(16, 4, (1, 1, 0.3), (1, 0.3, 0.1))),   # 5 sprites
    ]
    n = 24 * detail
    meshes = []
    V, F, uv = _grid(n, 8.0, 0.0)
    col = 0.5 + 0.5 * np.stack([np.cos(V[:, 0] / 2), np.cos(V[:, 1] / 2), np.full(len(V), 0.6)], -1)
    meshes.append(Mesh(V, F, colors=col, normals=np.tile([0, 0, 1.0], (len(V), 1)), material=1))
    Vd, Fd, Nd, _ = _uv_sphere(12 * detail, 48 * detail, 12.0, (0, 0, 0))
    up = Vd[:, 2] >= -0.5
    keep = up[Fd].all(axis=1)
    cold = 0.5 + 0.5 * np.stack([Nd[:, 0], Nd[:, 1], Nd[:, 2]], -1) * np.array([0.6, 0.6, 0.3])
    meshes.append(Mesh(Vd, Fd[keep], colors=cold, material=0))
    Vc, Fc, uvc = _cube(1.0, (3.0, 0.0, 1.0))
    meshes.append(Mesh(Vc, Fc, uvs=uvc, material=2))
    Vs, Fs, Ns, uvs = _uv_sphere(16 * detail, 32 * detail, 0.8, (0.0, 3.0, 1.3))
    meshes.append(Mesh(Vs, Fs, normals=Ns, uvs=uvs, material=3))
    Vt, Ft, Nt = _torus(32 * detail, 12 * detail, 0.8, 0.25, (-3.0, -1.0, 1.5))
    meshes.append(Mesh(Vt, Ft, normals=Nt, material=4, velocity=(0.0, 0.2, 0.0)))
    a = np.linspace(0, 2 * np.pi, 65)
    ring = np.stack([5 * np.cos(a), 5 * np.sin(a), np.full_like(a, 1.2)], -1)
    segs = np.stack([ring[:-1], ring[1:]], axis=1)
    axes = np.array([[[0, 0, 0.01], [2, 0, 0.01]], [[0, 0, 0.01], [0, 2, 0.01]], [[0, 0, 0.01], [0, 0, 2]]], float)
    lines = [Lines(segs, colors=np.tile([1.0, 1.0, 0.6], (len(segs), 1)), width_px=1.5),
             Lines(axes, colors=np.eye(3), width_px=2.0)]
    k = np.arange(12)
    centers = np.stack([4 * np.cos(k * np.pi / 6 + 0.2), 4 * np.sin(k * np.pi / 6 + 0.2), 2.5 + 0.5 * np.sin(k)], -1)
    parts = [Particles(centers, 0.25, colors=np.full((12, 3), 1.0), material=5, velocity=(0, 0, 0.1))]
    meshes[2].keyframes = [(0.0, (0.0, 0.0, 0.0)), (2.0, (0.0, 0.0, 0.5)), (4.0, (0.0, 0.0, 0.0))]
    return Scene(meshes=meshes, lines=lines, particles=parts, materials=mats, lights=default_lights(),
                 ambient=(0.15, 0.15, 0.15))


def default_lights() -> list:
    """Point, directional and spot lights (also given to mesh files loaded without a scene file)."""
    return [Light("point", position=(0.0, 0.0, 4.0), color=(0.8, 0.8, 0.8)),
            Light("directional", direction=(-0.3, -0.5, -1.0), color=(0.4, 0.4, 0.35)),
            Light("spot", position=(0.0, 0.0, 5.0), direction=(0.0, 3.0, -4.0), color=(0.9, 0.9, 1.0),
                  inner_deg=8.0, outer_deg=14.0)]
