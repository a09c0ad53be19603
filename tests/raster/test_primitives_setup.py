"""The fast per-frame triangle setup of :mod:`toolkit.raster.primitives` against independent float64
computations, and its threaded chunks against one chunk (bit for bit)."""

import dataclasses

import numpy as np
import pytest

import raster_helpers as rh
import toolkit.raster.primitives as pr
from toolkit.raster import Mesh, Scene
from toolkit.raster.primitives import build_primitives, edge_topology, setup_triangles

# float64 row-wise formulas against the column code: a few ulps of the magnitudes involved
REL_F64 = 1e-12


def _random_mesh(rng, n_vertices=3000, n_faces=20000):
    """Vertices around the eye (0.5-20 m, a few exactly duplicated and one at the eye), random faces
    (some degenerate: repeated indices, collinear)."""
    V = rng.normal(size=(n_vertices, 3)) * rng.uniform(0.5, 20.0, (n_vertices, 1))
    V[10:20] = V[0:10]  # unwelded duplicates
    V[25] = 0.0  # a vertex at the eye: its faces are culled
    V[30] = 2.0 * V[31]  # faces (30, 31, x) seen edge-on from the eye
    F = rng.integers(0, n_vertices, (n_faces, 3))
    F[:50, 2] = F[:50, 1]  # degenerate
    F[50:60, :2] = [30, 31]
    return V, F


def _fields(prims):
    return {f.name: getattr(prims, f.name) for f in dataclasses.fields(prims)}


@pytest.mark.parametrize("cull", [True, False])
def test_threaded_chunks_equal_one_chunk_bit_for_bit(cull, rng, monkeypatch):
    V, F = _random_mesh(rng)
    sc = Scene(meshes=[Mesh(V, F, colors=rng.random((len(V), 3)))])
    eye = np.array([0.3, -0.2, 0.1])
    monkeypatch.setattr(pr, "CHUNK_ROWS", 1 << 30)
    one = _fields(build_primitives(sc, eye, cull_back=cull))
    monkeypatch.setattr(pr, "CHUNK_ROWS", 777)  # many uneven chunks on 2 threads
    monkeypatch.setattr(pr, "SETUP_THREADS", 2)
    many = _fields(build_primitives(sc, eye, cull_back=cull))
    assert len(one["kind"]) > 1000
    for name in one:
        assert one[name].dtype == many[name].dtype, name
        np.testing.assert_array_equal(many[name], one[name], err_msg=name)


def _closest_point_distance(a, b, c):
    """Distance from the origin to triangle a, b, c (3,): Ericson's Voronoi-region walk, per triangle."""
    p = np.zeros(3)
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = ab @ ap, ac @ ap
    if d1 <= 0 and d2 <= 0:
        return np.linalg.norm(a)
    bp = p - b
    d3, d4 = ab @ bp, ac @ bp
    if d3 >= 0 and d4 <= d3:
        return np.linalg.norm(b)
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        return np.linalg.norm(a + d1 / (d1 - d3) * ab)
    cp = p - c
    d5, d6 = ab @ cp, ac @ cp
    if d6 >= 0 and d5 <= d6:
        return np.linalg.norm(c)
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        return np.linalg.norm(a + d2 / (d2 - d6) * ac)
    va = d3 * d6 - d5 * d4
    if va <= 0 and d4 - d3 >= 0 and d5 - d6 >= 0:
        return np.linalg.norm(b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))
    den = 1.0 / (va + vb + vc)
    return np.linalg.norm(a + ab * vb * den + ac * vc * den)


def test_fields_against_independent_float64_formulas(rng):
    n = 400
    A, B, C = (rng.normal(size=(n, 3)) * rng.uniform(0.5, 10.0, (n, 1)) for _ in range(3))
    fields, keep, flipped = setup_triangles(A, B, C)
    unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
    det_hat = np.einsum("ij,ij->i", unit(A), np.cross(unit(B), unit(C)))
    np.testing.assert_array_equal(flipped, det_hat < 0)
    np.testing.assert_array_equal(keep, np.abs(det_hat) > pr.DET_EPS)
    a, b, c = A[keep], B[keep], C[keep]
    fl = flipped[keep][:, None]
    b, c = np.where(fl, c, b), np.where(fl, b, c)  # drawn with det > 0
    np.testing.assert_array_equal(fields["pos"], np.stack([a, b, c], axis=1))
    scale = np.max(np.abs(np.stack([a, b, c], 1)), axis=(1, 2))
    e = np.stack([np.cross(a, b), np.cross(b, c), np.cross(c, a)], axis=1)
    np.testing.assert_allclose(fields["elen"], np.linalg.norm(e, axis=-1), rtol=REL_F64)
    np.testing.assert_allclose(fields["n"], unit(e), atol=REL_F64 * 1e3)  # unit vectors
    det = np.einsum("ij,ij->i", a, np.cross(b, c))
    assert np.all(fields["det"] > 0)
    err = np.abs(fields["det"] - det) / scale ** 3
    assert np.all(err <= REL_F64), err.max()
    np.testing.assert_allclose(fields["key"], np.linalg.norm((a + b + c) / 3, axis=1), rtol=REL_F64)
    rmax = np.max(np.linalg.norm(np.stack([a, b, c], 1), axis=-1), axis=1)
    np.testing.assert_allclose(fields["rmax"], rmax, rtol=REL_F64)
    nearest = np.array([_closest_point_distance(*t) for t in zip(a, b, c)])
    err = np.abs(fields["rmin"] - nearest)
    assert np.all(err <= 1e-9 * nearest + REL_F64 * scale), err.max()
    # the cap: unit axis; every vertex inside (cos >= |S|), the circle touches at least two of them
    s_hat, s_cos = fields["cap"][:, :3], fields["cap"][:, 3]
    np.testing.assert_allclose(np.linalg.norm(s_hat, axis=1), 1.0, atol=1e-14)
    cos = np.einsum("pkj,pj->pk", unit(np.stack([a, b, c], 1)), s_hat)
    assert np.all(cos >= s_cos[:, None] - 1e-12)
    assert np.all(np.sum(np.abs(cos - s_cos[:, None]) < 1e-9, axis=1) >= 2)


def test_front_to_back_order_is_the_stable_argsort(rng):
    key = rng.random(5000)
    np.testing.assert_array_equal(pr._front_to_back(key), np.argsort(key, kind="stable"))
    key[::7] = key[3]  # ties: input order
    key[5] = np.nan
    key[9] = np.nan
    np.testing.assert_array_equal(pr._front_to_back(key), np.argsort(key, kind="stable"))


def test_topology_cache_sees_arrays_changed_in_place():
    V, F = rh.icosphere(2)
    V, F = V.copy(), F.copy()
    mate, _ = edge_topology(F, V)
    assert edge_topology(F, V)[0] is mate  # the same arrays: cached
    F[0] = F[0, [0, 2, 1]]  # rewound in place: face 0 now runs along its edges the other way
    m2, s2 = edge_topology(F, V)
    m_fresh, s_fresh = edge_topology(F.copy(), V.copy())
    np.testing.assert_array_equal(m2, m_fresh)
    np.testing.assert_array_equal(s2, s_fresh)
    assert s2[:3].all() and not s2[3:].all()  # face 0's edges run like their neighbours' now
    V[F[5, 1]] = V[F[5, 0]]  # moved in place onto its neighbour: face 5's first edge is degenerate now
    m3, _ = edge_topology(F, V)
    np.testing.assert_array_equal(m3, edge_topology(F.copy(), V.copy())[0])
    assert m2[15] >= 0 and m3[15] == -1
