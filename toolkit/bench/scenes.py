"""Benchmark scenes: a given number of triangles spread over every direction around the eye.

Icospheres placed on a Fibonacci lattice of directions (so any map kind, fisheye or mirror dome, sees
content and silhouette edges) with smooth vertex colours (so colour PSNR means something).
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class ArrayScene:
    """Plain-array triangle scene: ``vertices (n, 3) float64`` world metres, ``faces (m, 3)``, ``colors (n, 3)``."""

    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray

    @property
    def n_triangles(self) -> int:
        return int(len(self.faces))


def fibonacci_directions(n: int) -> np.ndarray:
    """``(n, 3)`` unit vectors spread evenly over the sphere."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (1 + 5 ** 0.5) * i
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


def _icosphere(subdiv: int):
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdiv, radius=1.0)
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


def bench_scene(n_triangles: int, eye=(0.0, 0.0, 0.0), distance_m: float = 4.0, seed: int = 3) -> ArrayScene:
    """About ``n_triangles`` triangles in icospheres around ``eye`` (within a few percent)."""
    best = None
    for s in range(0, 7):
        per = 20 * 4 ** s
        count = max(1, round(n_triangles / per))
        if 8 <= count <= 600 or (s == 0 and n_triangles < 8 * per):
            cand = (abs(count * per - n_triangles), s, count)
            if best is None or cand < best:
                best = cand
    _, s, count = best
    unit_v, unit_f = _icosphere(s)
    rng = np.random.default_rng(seed)
    dirs = fibonacci_directions(count)
    # object radius: fill roughly a third of the solid angle with silhouettes
    radius = distance_m * np.sqrt(0.35 * 4.0 / count)
    verts, faces, cols = [], [], []
    for k, d in enumerate(dirs):
        r = radius * rng.uniform(0.6, 1.0)
        dist = distance_m * rng.uniform(0.8, 1.2)
        centre = np.asarray(eye, dtype=np.float64) + d * dist
        verts.append(centre + r * unit_v)
        faces.append(unit_f + k * len(unit_v))
        hue = rng.uniform(0, 1, 3)
        cols.append(np.clip(0.35 + 0.45 * hue + 0.2 * unit_v, 0, 1))
    return ArrayScene(np.concatenate(verts), np.concatenate(faces), np.concatenate(cols))
