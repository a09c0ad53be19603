"""Blend weights: sum to 1 on lit surface points, smooth falloff, black outside coverage, gamma."""

import numpy as np
import pytest

from tolerances import BLEND_SUM
from toolkit.bake.passes import bake_rays
from toolkit.bake.plan import COUNTERS, reset_counters
from toolkit.bake.raycast import TraceScene
from toolkit.bake.rays import LensRays, pinhole_dirs
from toolkit.bake.shapes import Rect
from toolkit.maps.blend import blend_weights, sample_weight, smoothstep

WALL = Rect(np.array([0.0, 3.0, 1.5]), np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, 1.0]), (8.0, 4.0))


def _pose(x, z=1.5):
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = [1, 0, 0], [0, 0, -1], [0, 1, 0], [x, 0, z]
    return m


def _bakes(size, xs=(-1.0, 1.0), throw=1.0):
    w, h = size
    k = np.array([[throw * w, 0, w / 2], [0, throw * w, h / 2], [0, 0, 1.0]])
    d, v = pinhole_dirs(k, size)
    rays = LensRays(np.zeros_like(d), d, v)
    return [bake_rays(TraceScene([WALL]), _pose(x), rays, name=f"p{i}") for i, x in enumerate(xs)]


def _displayed_sum(bakes, weights):
    """At every lit sample point: own weight + the others' weight maps sampled (bilinear) there."""
    errs = []
    for i, b in enumerate(bakes):
        pts, sid = b.world_position[b.hit], b.surface_id[b.hit]
        total = weights[i][b.hit].copy()
        for j, bj in enumerate(bakes):
            if j != i:
                total += sample_weight(weights[j], bj, pts, sid)[0]
        errs.append(np.abs(total - 1.0))
    return np.concatenate(errs)


def test_weights_sum_to_one_on_every_lit_point_at_640x360():
    bakes = _bakes((640, 360))
    w, sig, ov = blend_weights(bakes, falloff=0.1, gamma=2.2)
    assert 0.3 < ov[0].mean() < 0.36  # projectors 2 m apart, 4 m wide pictures at 3 m: 1/3 overlap
    assert _displayed_sum(bakes, w).max() < BLEND_SUM


def test_small_bake_sum_error_shrinks_with_the_ramp_width():
    bakes = _bakes((160, 90))
    e_narrow = _displayed_sum(bakes, blend_weights(bakes, falloff=0.1)[0]).max()
    e_wide = _displayed_sum(bakes, blend_weights(bakes, falloff=0.3)[0]).max()
    # bilinear sampling error ~ (pixels per ramp)^-2: 9 px -> < 1e-2, 27 px -> ~1e-3
    assert e_narrow < 1e-2 and e_wide < 1.5e-3 and e_wide < e_narrow / 4


def test_falloff_is_smooth_monotone_and_black_outside():
    bakes = _bakes((160, 90))
    w, sig, ov = blend_weights(bakes, falloff=0.1, gamma=2.0)
    row = w[0][45]
    # alone on the left, fading to 0 toward its right border through the overlap
    assert np.allclose(row[:40], 1.0)
    right = row[100:]
    assert (np.diff(right) <= 1e-12).all() and right[-1] < 0.01
    assert np.max(np.abs(np.diff(row))) < 0.1  # no step larger than 0.1 between neighbours
    np.testing.assert_allclose(sig[0], np.sqrt(w[0]), atol=1e-12)
    lonely = _bakes((64, 36), xs=(0.0,))
    w1, _, ov1 = blend_weights(lonely)
    assert (w1[0][lonely[0].hit] == 1.0).all() and not ov1[0].any()


def test_unlit_pixels_are_black_and_counters_count_blend():
    reset_counters()
    bakes = _bakes((80, 45), throw=0.3)  # wide lens: part of the picture misses the 8x4 m wall
    assert not bakes[0].hit.all()
    w, sig, _ = blend_weights(bakes)
    assert (w[0][~bakes[0].hit] == 0).all() and (sig[0][~bakes[0].hit] == 0).all()
    assert np.isfinite(w[0]).all()
    assert COUNTERS["blend"] == 1


@pytest.mark.parametrize("x", [-0.5, 0.0, 0.5, 1.0, 2.0])
def test_smoothstep_is_clamped(x):
    y = float(smoothstep(np.array(x)))
    assert 0.0 <= y <= 1.0 and (y == 0.0 if x <= 0 else True) and (y == 1.0 if x >= 1 else True)


def test_room_mapping_overlap_matches_an_independent_projection(small_venue):
    """Where the blend says another projector lights a point, projecting it into that projector agrees."""
    from toolkit.bake.passes import bake_projector
    from toolkit.bake.rays import lens_distortion
    from toolkit.bake.scene import build_trace_scene

    venue, _ = small_venue("room-mapping", size=(240, 135))
    scene = build_trace_scene(venue)
    bakes = [bake_projector(venue, p, scene=scene) for p in venue.projectors]
    _, _, overlap = blend_weights(bakes)

    def lit_by(j, pts):
        p, b = venue.projectors[j], bakes[j]
        m = p.world_from_projector()
        cam = (pts - m[:3, 3]) @ m[:3, :3]
        k = p.lens.camera_matrix(tuple(p.resolution))
        z = cam[:, 2]
        xy = cam[:, :2] / np.where(z > 0, z, 1.0)[:, None]
        dist = lens_distortion(p.lens)
        xy = dist.distort(xy) if dist is not None else xy
        u, v = xy[:, 0] * k[0, 0] + k[0, 2], xy[:, 1] * k[1, 1] + k[1, 2]
        w, h = p.resolution
        inside = (z > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
        c, r = np.clip(u.astype(int), 0, w - 1), np.clip(v.astype(int), 0, h - 1)
        return inside & b.hit[r, c] & (np.linalg.norm(b.world_position[r, c] - pts, axis=1) < 0.05)

    for i, b in enumerate(bakes):
        pts = b.world_position[b.hit]
        ref = np.zeros(len(pts), dtype=bool)
        for j in range(len(bakes)):
            if j != i:
                ref |= lit_by(j, pts)
        got = overlap[i][b.hit]
        assert ref.mean() > 0.3 if i != 1 else ref.mean() > 0.5
        # they differ only in the one-pixel band along the other picture's border (nearest-pixel reference)
        assert np.mean(got != ref) < 0.02, (venue.projectors[i].name, got.mean(), ref.mean())


def test_locator_does_not_place_a_point_in_an_unlit_pixel():
    """A point of the surface behind an unlit column (the mirror's shadow, a masked ray) is found by its
    lit neighbours' fit but lands in the unlit pixel: it is not lit by this projector."""
    from toolkit.maps.blend import CoverageLocator

    h, w = 8, 8
    jj, ii = np.mgrid[0:h, 0:w]
    # a wall at y = 2 m, 1 cm pixels: pixel (i, j) centre at x = 0.01 (i + 0.5), z = -0.01 (j + 0.5)
    wp = np.stack([0.01 * (ii + 0.5), np.full((h, w), 2.0), -0.01 * (jj + 0.5)], axis=-1)
    hit = np.ones((h, w), dtype=bool)
    hit[:, 5] = False
    loc = CoverageLocator(wp, hit, np.zeros((h, w), dtype=np.int32))
    pts = np.array([[0.01 * 5.5, 2.0, -0.01 * 3.5],    # the unlit column's centre
                    [0.01 * 4.25, 2.0, -0.01 * 3.5]])  # inside lit column 4
    u, v, found = loc.locate(pts, np.zeros(2, dtype=np.int32))
    assert found.tolist() == [False, True]
    assert abs(u[1] - 4.25) < 1e-9 and abs(v[1] - 3.5) < 1e-9
    assert u[0] == 0.0 and v[0] == 0.0


def test_locator_nearest_first_picks_as_one_nearest_k_query():
    """``locate`` asks the k-d tree for the nearest sample first and for the NEAREST_K nearest only
    where that one is not acceptable: the same pick as one NEAREST_K query for every point, on a
    corner where two walls meet (the case NEAREST_K is for), jittered so that no two samples tie."""
    from toolkit.maps.blend import NEAREST_K, CoverageLocator

    class OneQuery(CoverageLocator):
        def _pick(self, points, surface_id, normals, kk, bound):
            return super()._pick(points, surface_id, normals, NEAREST_K, bound)

    rng = np.random.default_rng(7)
    h, w = 24, 32
    jj, ii = np.mgrid[0:h, 0:w].astype(np.float64)
    s = 0.01 * (ii + 0.5 + 0.05 * rng.standard_normal((h, w)))
    z = -0.01 * (jj + 0.5 + 0.05 * rng.standard_normal((h, w)))
    left = ii < w // 2  # wall 0 along x, wall 1 turning 90 degrees into y at the picture's middle
    x0 = 0.01 * (w // 2)
    wp = np.where(left[..., None], np.stack([s, np.full((h, w), 2.0), z], -1),
                  np.stack([np.full((h, w), x0), 2.0 - (s - x0), z], -1))
    normals = np.where(left[..., None], [0.0, -1.0, 0.0], [-1.0, 0.0, 0.0])
    sid = np.where(left, 0, 1).astype(np.int32)
    hit = rng.random((h, w)) > 0.1
    args = (wp, hit, sid)
    pick = rng.integers(0, h * w, 3000)
    pts = wp.reshape(-1, 3)[pick] + 0.004 * rng.standard_normal((3000, 3))
    psid, pn = sid.reshape(-1)[pick], normals.reshape(-1, 3)[pick]
    got = CoverageLocator(*args, normals=normals).locate(pts, psid, pn)
    ref = OneQuery(*args, normals=normals).locate(pts, psid, pn)
    assert 0.3 < got[2].mean() < 1.0  # some found, some not
    for a, b in zip(got, ref):
        assert np.array_equal(a, b)
