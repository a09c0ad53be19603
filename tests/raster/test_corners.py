"""The corner model: a triangle's three edge ramps combined by their pairwise overlaps
(toolkit.raster.fragments.overlap_coverage, GLSL twin vs_corners) instead of their minimum (1b)."""

import numpy as np
import pytest
from scipy.ndimage import maximum_filter, minimum_filter

import raster_helpers as rh
from toolkit.errors import InputError
from toolkit.raster import Mesh, Scene, rasterize_reference
from toolkit.raster.fragments import CORNER_MODELS, overlap_coverage, pair_overlap

EYE = np.zeros(3)


def test_pair_overlap_limits():
    u1, u2 = np.array([0.3, 0.7, 0.6]), np.array([0.4, 0.5, 0.9])
    np.testing.assert_allclose(pair_overlap(u1, u2, 1.0), np.minimum(u1, u2))  # nested half-planes
    np.testing.assert_allclose(pair_overlap(u1, u2, 0.0), u1 * u2)  # perpendicular: independent
    np.testing.assert_allclose(pair_overlap(u1, u2, -1.0), np.maximum(u1 + u2 - 1.0, 0.0))  # opposite
    # linear in |c| between the product and the limit of its side
    np.testing.assert_allclose(pair_overlap(u1, u2, 0.25), 0.75 * u1 * u2 + 0.25 * np.minimum(u1, u2))
    np.testing.assert_allclose(pair_overlap(u1, u2, -0.5), 0.5 * u1 * u2 + 0.5 * np.maximum(u1 + u2 - 1.0, 0.0))


def test_overlap_coverage_is_the_minimum_where_at_most_one_ramp_is_partial(rng):
    r = rng.uniform(0.0, 1.0, 1000)
    c = rng.uniform(-1.0, 1.0, (3, 1000))
    ones = np.ones(1000)
    for args in ((r, ones, ones), (ones, r, ones), (ones, ones, r)):
        np.testing.assert_array_equal(overlap_coverage(*args, *c), r)
    # hard (0 / 1) edges, as a mesh's internal edges: the minimum
    h = rng.integers(0, 2, (3, 1000)).astype(np.float64)
    np.testing.assert_array_equal(overlap_coverage(*h, *c), h.min(axis=0))
    zero = np.zeros(1000)
    np.testing.assert_array_equal(overlap_coverage(zero, r, r, *c), zero)


def test_overlap_coverage_keeps_to_its_bounds(rng):
    r = rng.uniform(0.0, 1.0, (3, 20000))
    c = rng.uniform(-1.0, 1.0, (3, 20000))
    cov = overlap_coverage(*r, *c)
    assert np.all(cov <= r.min(axis=0) + 1e-15)
    assert np.all(cov >= np.maximum(r.sum(axis=0) - 2.0, 0.0) - 1e-15)


def test_box_pixels_near_small_planar_triangles(rng):
    """By hand, in the plane: random triangles of 0.5-4 px, unit box pixels at random offsets near them,
    each edge's ramp clamp(d + 1/2, 0, 1) from its signed distance d in pixels (pstep's, unit gradient),
    against the box's covered part counted on 32x32 sub-samples. The overlap model's mean error on the
    partly covered pixels is at most 0.6 of the minimum's (measured: 0.016 against 0.078)."""
    n = 3000
    size = rng.uniform(0.5, 4.0, n)
    P = rng.normal(size=(n, 3, 2)) * size[:, None, None]
    e1, e2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    ccw = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] > 0
    P[~ccw] = P[~ccw][:, ::-1]
    ctr = P.mean(axis=1) + rng.uniform(-1.0, 1.0, (n, 2)) * (size[:, None] * 0.8 + 0.5)
    nrm = []
    for k in range(3):  # inward unit normal of edge k (vertex k to k + 1)
        e = P[:, (k + 1) % 3] - P[:, k]
        nk = np.stack([-e[:, 1], e[:, 0]], axis=1)
        nrm.append(nk / np.linalg.norm(nk, axis=1, keepdims=True))
    dist = [np.einsum("ij,ij->i", ctr - P[:, k], nrm[k]) for k in range(3)]
    r = [np.clip(dk + 0.5, 0.0, 1.0) for dk in dist]
    c = [np.einsum("ij,ij->i", nrm[a], nrm[b]) for a, b in ((0, 1), (1, 2), (2, 0))]
    off = (np.arange(32) + 0.5) / 32 - 0.5
    sx, sy = np.meshgrid(off, off)
    inside = np.ones((n, 1024), bool)
    for k in range(3):
        q = ctr[:, None, :] + np.stack([sx.ravel(), sy.ravel()], axis=1)[None] - P[:, k][:, None, :]
        inside &= np.einsum("ijk,ik->ij", q, nrm[k]) >= 0
    exact = inside.mean(axis=1)
    part = (exact > 0) & (exact < 1)
    e_overlap = np.abs(overlap_coverage(*r, *c) - exact)[part].mean()
    e_min = np.abs(np.minimum(r[0], np.minimum(r[1], r[2])) - exact)[part].mean()
    assert part.sum() > 1000
    assert e_overlap <= 0.6 * e_min, (e_overlap, e_min)


def test_a_box_pixel_at_a_right_angled_corner_is_exact():
    """Edges along the pixel's axes (c = 0): the covered part of a unit box at offsets (x, y) of the corner
    is (1/2 + x)(1/2 + y), which the ramps' product gives and their minimum does not."""
    x, y = np.meshgrid(np.linspace(-0.5, 0.5, 11), np.linspace(-0.5, 0.5, 11))
    r1, r2 = 0.5 + x, 0.5 + y
    exact = r1 * r2
    cov = overlap_coverage(r1, r2, np.ones_like(r1), 0.0, 0.0, 0.0)
    np.testing.assert_allclose(cov, exact, atol=1e-15)
    assert np.abs(np.minimum(r1, r2) - exact).max() >= 0.25  # the pixel centred on the corner: 1/2, not 1/4


def _small_triangles(n_side: int, size_deg: float, rng):
    """Triangles of ``size_deg`` on a grid of directions in front of the eye (+X), none overlapping,
    randomly rotated and shaped: two to three pixels of the 128x96 fisheye each."""
    V, F = [], []
    for i, az in enumerate(np.linspace(-60, 60, n_side)):
        for el in np.linspace(-40, 40, n_side):
            a, e = np.radians(az), np.radians(el)
            d = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
            u = np.cross(d, [0.0, 0.0, 1.0])
            u /= np.linalg.norm(u)
            w = np.cross(d, u)
            th = rng.uniform(0, 2 * np.pi) + np.array([0.0, 2.1, 4.0]) + rng.uniform(-0.4, 0.4, 3)
            rad = 3.0 * np.radians(size_deg) / 2
            pts = 3.0 * d + rad * (np.cos(th)[:, None] * u + np.sin(th)[:, None] * w)
            F.append(np.arange(3) + len(V) * 3)
            V.append(pts)
    return np.concatenate(V), np.array(F)


def test_small_triangles_are_covered_better_than_by_the_minimum(rng, capsys):
    mm = rh.MapMaker(rh.fisheye_dirs, (128, 96), fov_deg=180.0)
    d, v = mm.map()
    V, F = _small_triangles(14, 3.5, rng)
    ref = rh.supersampled_coverage(mm, V, F, EYE, n=16)
    edge = (ref > 0) & (ref < 1)
    pure = minimum_filter(ref, 3) == maximum_filter(ref, 3)
    sc = Scene(meshes=[Mesh(V, F)])
    err = {}
    for step in ("pstep", "gpstep"):
        for model in CORNER_MODELS:
            cov = rasterize_reference(sc, d, v, EYE, step=step, hsr="sum", corners=model).coverage
            err[step, model] = float(np.abs(cov - ref)[edge].mean())
            assert np.abs(cov - ref)[pure].max() == 0.0  # interior and empty pixels stay exact
    with capsys.disabled():
        print("\n[raster] small triangles, mean edge coverage error: "
              + ", ".join(f"{s}/{m} {e:.4f}" for (s, m), e in err.items()))
    assert edge.sum() > 1000
    for step in ("pstep", "gpstep"):
        assert err[step, "overlap"] <= 0.75 * err[step, "min"]


def test_long_edges_are_unchanged(rng):
    """A triangle of many pixels: only its three corner neighbourhoods differ from the minimum."""
    mm = rh.MapMaker(rh.fisheye_dirs, (128, 96), fov_deg=180.0)
    d, v = mm.map()
    V = np.array([[3.0, -2.0, -1.7], [3.0, 2.2, -0.3], [2.5, 0.1, 2.0]])
    sc = Scene(meshes=[Mesh(V, [[0, 1, 2]])])
    a = rasterize_reference(sc, d, v, EYE, hsr="sum", corners="overlap").coverage
    b = rasterize_reference(sc, d, v, EYE, hsr="sum", corners="min").coverage
    differ = np.abs(a - b) > 0
    assert 0 < differ.sum() <= 3 * 9  # a few pixels at each corner
    ref = rh.supersampled_coverage(mm, V, [[0, 1, 2]], EYE, n=16)
    assert np.abs(a - ref)[differ].mean() < np.abs(b - ref)[differ].mean()


def test_bad_corner_model():
    d = np.zeros((2, 2, 3))
    d[..., 2] = 1
    with pytest.raises(InputError, match="corners 'max' .*allowed: overlap, min"):
        rasterize_reference(Scene(), d, np.ones((2, 2), bool), EYE, corners="max")


@pytest.mark.gl
@pytest.mark.parametrize("model", CORNER_MODELS)
def test_gl_matches_the_reference_in_each_corner_model(gl_ctx, rng, model):
    from toolkit.raster.gl_raster import Rasterizer

    mm = rh.MapMaker(rh.fisheye_dirs, (128, 96), fov_deg=180.0)
    d, v = mm.map()
    V, F = _small_triangles(10, 3.5, rng)
    sc = Scene(meshes=[Mesh(V, F)])
    for step in ("pstep", "gpstep"):
        ref = rasterize_reference(sc, d, v, EYE, step=step, corners=model)
        with Rasterizer(gl_ctx, d, v, tile=8) as r:
            g = r.render(sc, EYE, step, corners=model)
        assert np.abs(g.coverage - ref.coverage).max() <= 1e-3
        assert np.isfinite(g.coverage).all()
