"""The GL viewer-map pass: map-only updates (one packed texel), brightness once, parity with float64."""

import numpy as np
import pytest

from tolerances import GLSL_PARITY_RAD
from toolkit.bake.plan import COUNTERS, reset_counters
from toolkit.maps.gl_pass import UNLIT, ViewerMapPass, lit_spans, oct_decode, oct_encode, pack_viewer_input
from toolkit.maps.viewer import brightness_mask, viewer_map


def _dome(rng, shape, radius=2.5):
    p = rng.normal(size=shape + (3,))
    p[..., 2] = np.abs(p[..., 2])
    p = radius * p / np.linalg.norm(p, axis=-1, keepdims=True)
    return p, -p / radius


def _max_angle(a, b):
    a, b = a.astype(np.float64), b.astype(np.float64)
    return float(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)).max())


def test_octahedral_normals_round_trip_within_1e4_rad(rng):
    n = rng.normal(size=(5000, 3))
    n = np.concatenate([n, np.eye(3), -np.eye(3)])
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    words = oct_encode(n)
    assert words.dtype == np.uint32 and not (words == UNLIT).any()
    assert _max_angle(oct_decode(words), n) < 1e-4
    np.testing.assert_allclose(oct_decode(oct_encode([0.0, 0.0, -1.0])), [0.0, 0.0, -1.0], atol=1e-12)


def test_packed_input_holds_float32_positions_and_the_unlit_marker(rng):
    s, n = _dome(rng, (3, 5))
    ok = np.ones((3, 5), bool)
    ok[1, 2] = False
    pk = pack_viewer_input(s, ok, n)
    assert pk.shape == (3, 5, 4) and pk.dtype == np.uint32
    np.testing.assert_array_equal(pk[ok][:, :3].view(np.float32), s[ok].astype(np.float32))
    assert pk[1, 2, 3] == UNLIT and (pk[1, 2, :3] == 0).all()
    s2, n2 = s.copy(), n.copy()
    s2[1, 2], n2[1, 2] = np.nan, np.nan  # whatever an unlit pixel holds
    with np.errstate(all="raise"):
        np.testing.assert_array_equal(pack_viewer_input(s2, ok, n2), pk)
    assert (pack_viewer_input(s, ok)[ok][:, 3] == 0).all()


def test_lit_spans_cover_every_lit_pixel_and_no_empty_tile(rng):
    ok = np.zeros((37, 61), bool)
    ok[3:20, 5:9] = True
    ok[30, 60] = True
    tri = lit_spans(ok, tile=8)
    cover = np.zeros(ok.shape, bool)
    for t in tri:
        (xa, ya), (xb, yb) = t[0], t[2]
        cover[int(ya):int(yb), int(xa):int(xb)] = True
    assert cover[ok].all()
    # tile rows 0-2 (y 0..24) over tile columns 0-1 (x 0..16); the lone pixel's tile (3, 7) is
    # y 24..32, x 56..61 (clipped to the picture)
    assert cover.sum() == 3 * 8 * 16 + 8 * 5
    assert len(tri) == 4 and tri.max() <= 61
    assert lit_spans(np.zeros((4, 4), bool)).shape == (0, 6, 2)


@pytest.mark.gl
@pytest.mark.parametrize("mode", ["fragment", "compute"])
def test_map_only_update_matches_float64_and_skips_the_brightness(gl_ctx, rng, mode):
    s, n = _dome(rng, (70, 150))  # not a multiple of the tile or work-group size
    ok = rng.random(s.shape[:2]) > 0.3
    ok[:, 128:] = False  # whole unlit 64 px tiles: never drawn, must stay 0
    path = rng.uniform(1.0, 5.0, ok.shape)
    cos = rng.uniform(0.0, 1.0, ok.shape)
    rot = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    br, _ = brightness_mask(path, ok, cos_incidence=cos, vignetting=0.2, principal_point=(30.0, 10.0))
    reset_counters()
    with ViewerMapPass(gl_ctx, s, ok, normals=n, path_length=path, cos_incidence=cos, vignetting=0.2,
                       principal_point=(30.0, 10.0), rotation=rot, mode=mode) as gp:
        built = dict(COUNTERS)
        assert built["inverse_square"] == 1 and built["incidence"] == 1 and built["vignetting"] == 1
        b0 = gp.brightness_texture.read()
        for eye in ([0.2, -0.4, 1.1], [0.0, 0.0, 6.0], [-0.5, 0.3, 0.4]):  # the middle one: outside the dome
            gp.update(eye)
            d, v, b = gp.read()
            dr, vr = viewer_map(s, ok, eye, normals=n, rotation=rot)
            assert (v == vr).all()
            assert _max_angle(d[v], dr[v]) < GLSL_PARITY_RAD
            assert (d[~v] == 0).all()
            if mode == "fragment":
                assert gp.n_span_vertices == 2 * 6  # two tile rows, one span each
            assert gp.brightness_texture.read() == b0  # untouched by the map updates
            assert np.abs(b - br).max() < 1e-6
        assert 0.2 < vr.mean() < 0.7  # the last eye is inside: a real mix was checked before it
        assert gp.counts == {"map": 3, "brightness": 1}
        assert dict(COUNTERS) == built  # no brightness term ran per update
        assert "u_q_max" not in gp.program and "u_eye" in gp.program


@pytest.mark.gl
@pytest.mark.parametrize("mode", ["fragment", "compute"])
def test_the_packed_normal_mask_follows_its_numpy_twin_at_grazing_eyes(gl_ctx, rng, mode):
    s, n = _dome(rng, (32, 48))
    ok = np.ones(s.shape[:2], bool)
    eye = np.array([0.3, 0.1, 4.0])  # outside, above the top: a lit cap and its near-tangent rim
    with ViewerMapPass(gl_ctx, s, ok, normals=n, mode=mode) as gp:
        gp.update(eye)
        _, v, _ = gp.read()
    n16 = oct_decode(oct_encode(n))
    twin = np.sum(n16 * (s - eye), axis=-1) < 0.0
    rel = s - eye
    cosang = np.sum(n * rel, axis=-1) / np.linalg.norm(rel, axis=-1)
    _, vr = viewer_map(s, ok, eye, normals=n)
    assert (v == twin).all()
    assert (v == vr)[np.abs(cosang) > 1e-4].all()
    assert 0.05 < v.mean() < 0.95


@pytest.mark.gl
@pytest.mark.parametrize("mode", ["fragment", "compute"])
def test_full_update_reruns_the_glsl_brightness_and_agrees(gl_ctx, rng, mode):
    s, n = _dome(rng, (21, 30))
    ok = rng.random(s.shape[:2]) > 0.2
    path = rng.uniform(1.0, 5.0, ok.shape)
    eye = [0.1, 0.2, 1.0]
    with ViewerMapPass(gl_ctx, s, ok, normals=n, path_length=path, vignetting=0.3, mode=mode) as gp:
        gp.update(eye)
        d_map, v_map, b_once = gp.read()
        gp.update(eye, brightness=True)
        d_full, v_full, b_full = gp.read()
        assert gp.counts == {"map": 2, "brightness": 2}
        gp.update([0.0, 0.0, 0.5])  # back to the map-only pass after a full one
        d2, v2, _ = gp.read()
    br, _ = brightness_mask(path, ok, vignetting=0.3)
    assert (v_map == v_full).all() and np.abs(d_map - d_full).max() < 1e-6
    assert np.abs(b_full - br).max() < 1e-6 and np.abs(b_once - br).max() < 1e-6
    dr, vr = viewer_map(s, ok, [0.0, 0.0, 0.5], normals=n)
    assert (v2 == vr).all() and _max_angle(d2[v2], dr[v2]) < GLSL_PARITY_RAD


@pytest.mark.gl
def test_a_projector_that_lights_nothing_gives_an_empty_map(gl_ctx):
    with ViewerMapPass(gl_ctx, np.zeros((9, 16, 3)), np.zeros((9, 16), bool)) as gp:
        gp.update([0.0, 0.0, 1.0])
        d, v, b = gp.read()
        assert gp.n_span_vertices == 0
    assert not v.any() and (d == 0).all() and (b == 0).all()
