"""Viewer map (eq. 34a) and brightness (34b): numpy reference, GLSL parity, masks, counters."""

import numpy as np
import pytest

from tolerances import GLSL_PARITY_RAD
from toolkit.bake.plan import COUNTERS, reset_counters
from toolkit.errors import InputError
from toolkit.maps.gl_pass import ViewerMapPass
from toolkit.maps.viewer import brightness_mask, viewer_dir, viewer_map, vignetting_rho2


def _dome_points(rng, shape=(48, 64), radius=2.5):
    p = rng.normal(size=shape + (3,))
    p[..., 2] = np.abs(p[..., 2])
    p = radius * p / np.linalg.norm(p, axis=-1, keepdims=True)
    return p, -p / radius  # inward (lit-side) normals


def test_viewer_map_is_unit_and_points_at_the_surface(rng):
    s, n = _dome_points(rng)
    ok = rng.random(s.shape[:2]) > 0.2
    eye = np.array([0.1, 0.5, 1.2])
    d, v = viewer_map(s, ok, eye, normals=n)
    assert (v == ok).all()  # inside the dome every lit point faces the eye
    np.testing.assert_allclose(np.linalg.norm(d[v], axis=-1), 1.0, atol=1e-12)
    t = np.sum((s[v] - eye) * d[v], axis=-1)
    np.testing.assert_allclose(eye + t[:, None] * d[v], s[v], atol=1e-12)
    assert (d[~v] == 0).all()


def test_viewer_outside_the_dome_or_at_a_surface_point_is_masked(rng):
    s, n = _dome_points(rng)
    ok = np.ones(s.shape[:2], dtype=bool)
    d, v = viewer_map(s, ok, [0.0, 0.0, 10.0], normals=n)  # above the dome: sees the back sides
    assert v.mean() < 0.5 and np.isfinite(d).all()
    d2, v2 = viewer_map(s, ok, s[3, 4], normals=n)
    assert not v2[3, 4] and (d2[3, 4] == 0).all() and np.isfinite(d2).all()
    with pytest.raises(InputError, match="viewer position"):
        viewer_dir(s, [0.0, np.nan, 1.0])


def test_rotation_w_prime_rotates_the_map(rng):
    s, _ = _dome_points(rng, (4, 5))
    ok = np.ones((4, 5), dtype=bool)
    a = np.radians(30.0)
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
    d0, _ = viewer_map(s, ok, np.zeros(3))
    d1, _ = viewer_map(s, ok, np.zeros(3), rotation=rot)
    np.testing.assert_allclose(d1, d0 @ rot, atol=1e-12)


def test_brightness_is_inverse_square_normalized_to_the_farthest(rng):
    path = rng.uniform(1.0, 4.0, (10, 12))
    ok = rng.random((10, 12)) > 0.3
    m, qmax = brightness_mask(path, ok)
    np.testing.assert_allclose(m[ok], (path[ok] / path[ok].max()) ** 2, rtol=1e-12)
    assert (m[~ok] == 0).all() and m.max() == pytest.approx(1.0)
    assert qmax == pytest.approx(path[ok].max() ** 2)


def test_incidence_and_vignetting_terms_and_counters(rng):
    path = np.full((9, 16), 2.0)
    ok = np.ones((9, 16), dtype=bool)
    cos = np.linspace(0.2, 1.0, 16)[None].repeat(9, 0)
    reset_counters()
    m, _ = brightness_mask(path, ok, cos_incidence=cos)
    assert COUNTERS["incidence"] == 1 and COUNTERS["vignetting"] == 0
    np.testing.assert_allclose(m, 0.2 / cos, rtol=1e-12)  # grazing points get the most light
    m2, _ = brightness_mask(path, ok, vignetting=0.5)
    rho2 = vignetting_rho2((16, 9))
    np.testing.assert_allclose(m2, (1 - 0.5 * rho2.max()) / (1 - 0.5 * rho2), rtol=1e-12)
    assert COUNTERS["vignetting"] == 1
    assert rho2.max() < 1.0 and rho2.min() > 0.0


@pytest.mark.gl
@pytest.mark.parametrize("mode", ["fragment", "compute"])
def test_gl_pass_matches_numpy_reference(gl_ctx, rng, mode):
    s, n = _dome_points(rng, (37, 61))  # not a multiple of the work-group size
    ok = rng.random(s.shape[:2]) > 0.1
    path = rng.uniform(1.0, 5.0, ok.shape)
    cos = rng.uniform(0.0, 1.0, ok.shape)
    eye = np.array([0.2, -0.4, 1.1])
    with ViewerMapPass(gl_ctx, s, ok, normals=n, path_length=path, cos_incidence=cos, vignetting=0.2,
                       principal_point=(30.0, 10.0), mode=mode) as gp:
        gp.update(eye)
        d, v, b = gp.read()
    dr, vr = viewer_map(s, ok, eye, normals=n)
    br, _ = brightness_mask(path, ok, cos_incidence=cos, vignetting=0.2, principal_point=(30.0, 10.0))
    assert (v == vr).all()
    a, r = d[v].astype(np.float64), dr[v]
    ang = np.arctan2(np.linalg.norm(np.cross(a, r), axis=-1), np.sum(a * r, axis=-1))
    assert ang.max() < GLSL_PARITY_RAD
    assert np.abs(b - br).max() < 1e-6
    assert (d[~v] == 0).all() and (b[~ok] == 0).all()


@pytest.mark.gl
@pytest.mark.parametrize("mode", ["fragment", "compute"])
def test_gl_pass_update_follows_the_eye(gl_ctx, rng, mode):
    s, n = _dome_points(rng, (8, 8))
    ok = np.ones((8, 8), dtype=bool)
    with ViewerMapPass(gl_ctx, s, ok, mode=mode) as gp:
        for eye in ([0, 0, 0.5], [0.5, -0.5, 1.0]):
            gp.update(eye)
            d, v, b = gp.read()
            dr, _ = viewer_map(s, ok, eye)
            assert np.abs(d - dr).max() < 1e-5
            assert (b[ok] == 1.0).all()  # no path given: no inverse-square term


def test_gl_pass_rejects_an_unknown_mode(gl_ctx):
    with pytest.raises(InputError, match="allowed fragment, compute"):
        ViewerMapPass(gl_ctx, np.zeros((2, 2, 3)), np.ones((2, 2), bool), mode="cuda")


@pytest.mark.gl
def test_gl_pass_from_a_venue_bake_matches_compute_maps(gl_ctx, small_venue, tmp_path):
    from toolkit.bake.cache import bake_venue
    from toolkit.maps.compute import compute_maps

    venue, _ = small_venue("mirror-dome", size=(80, 45))
    bakes = bake_venue(venue, tmp_path / "bake")
    ref = compute_maps(venue, bakes, occlusion=False).projectors[0]
    with ViewerMapPass.from_bake(gl_ctx, bakes.projectors[0].bake, venue) as gp:
        gp.update(venue.viewer.position)
        d, v, b = gp.read()
    assert (v == ref.valid).all()
    assert np.abs(d - ref.dirs).max() < 1e-5 and np.abs(b - ref.brightness).max() < 1e-5
