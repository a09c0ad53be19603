"""The benchmark's baselines must themselves be right before they judge anything."""

import numpy as np
import pytest

from toolkit.bench.baselines import CubeFaceBaseline, interpolate_map, raycast_render, subpixel_offsets


def fisheye_map(w, h, fov_deg=180.0):
    """Equidistant fisheye (OpenCV frame), the test's own independent model."""
    s = (np.arange(w) + 0.5) / w * 2 - 1
    t = (np.arange(h) + 0.5) / h * 2 - 1
    fx, fy = np.meshgrid(s, t * h / w)
    r = np.hypot(fx, fy)
    theta = r * np.radians(fov_deg) / 2
    valid = r <= 1.0
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(r > 0, np.sin(theta) / np.where(r > 0, r, 1), 1.0)
    d = np.stack([fx * k, fy * k, np.cos(theta)], axis=-1)
    d[~valid] = 0
    return d, valid


def scene_quad(z=2.0, half=1.0):
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]], dtype=np.float64)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    c = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], dtype=np.float64)
    return v, f, c


def test_subpixel_offsets_grid():
    o = subpixel_offsets(4)
    assert o.shape == (16, 2)
    np.testing.assert_allclose(o.mean(axis=0), 0.0, atol=1e-15)
    assert o.min() == pytest.approx(-0.375) and o.max() == pytest.approx(0.375)


def test_interpolate_map_at_zero_offset_is_identity():
    d, v = fisheye_map(32, 32)
    di, vi = interpolate_map(d, v, np.zeros((1, 2)))
    np.testing.assert_allclose(di[vi[..., 0], 0], d[vi[..., 0]], atol=1e-12)


def test_raycast_quad_coverage_matches_solid_angle_footprint():
    d, v = fisheye_map(64, 64)
    verts, faces, cols = scene_quad()
    sd, sv = interpolate_map(d, v, subpixel_offsets(4))
    fr = raycast_render(verts, faces, cols, sd, sv, np.zeros(3))
    # analytic: a centre ray hits iff |x/z|,|y/z| <= 0.5; check pixels well inside and well outside
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.abs(d[..., 0] / d[..., 2]); w = np.abs(d[..., 1] / d[..., 2])
    inside = v & (d[..., 2] > 0) & (np.maximum(u, w) < 0.4)
    outside = v & ((d[..., 2] <= 0) | (np.maximum(u, w) > 0.6))
    assert inside.sum() > 50 and outside.sum() > 50
    assert np.all(fr.coverage[inside] == 1.0)
    assert np.all(fr.coverage[outside] == 0.0)
    # distance depth of the centre-ish pixels: z / cos
    np.testing.assert_allclose(fr.depth[inside], 2.0 / d[inside][:, 2], rtol=1e-3)


def test_raycast_chunks_and_colours(monkeypatch):
    """The frame does not depend on how the rays are chunked (chunks that split a pixel's samples
    included), and a sample's colour is the barycentric mix of its face's vertex colours: on the
    quad's diagonal-free half x > y > 0 (face 0,1,2) the colour of a fully covered pixel is the
    mean over its samples of the exact per-sample interpolation."""
    import toolkit.bench.baselines as bl

    d, v = fisheye_map(96, 80)
    v[::7, ::5] = False  # scattered invalid pixels
    verts, faces, cols = scene_quad()
    sd, sv = interpolate_map(d, v, subpixel_offsets(3))
    sv[1::3, :, 4] = False  # and invalid single samples
    whole = raycast_render(verts, faces, cols, sd, sv, np.zeros(3))
    monkeypatch.setattr(bl, "RAY_CHUNK", 37)  # 4 pixels of 9 samples and one sample over
    parts = raycast_render(verts, faces, cols, sd, sv, np.zeros(3))
    for a, b in ((whole.coverage, parts.coverage), (whole.color, parts.color), (whole.depth, parts.depth)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    assert np.isfinite(whole.color).all() and np.all(whole.coverage[~v] == 0)
    # per-sample barycentric colour of face (0, 1, 2) at z = 2: x = -1 + 2 b1 + 2 b2, y = -1 + 2 b2
    with np.errstate(invalid="ignore", divide="ignore"):
        px, py = 2.0 * sd[..., 0] / sd[..., 2], 2.0 * sd[..., 1] / sd[..., 2]
    b2 = (py + 1) / 2
    b1 = (px + 1) / 2 - b2
    b0 = 1 - b1 - b2
    exp = (b0[..., None] * cols[0] + b1[..., None] * cols[1] + b2[..., None] * cols[2])
    face0 = sv & (sd[..., 2] > 0) & (px > py + 0.05) & (px < 0.95) & (py > -0.95)
    pick = face0.all(axis=-1) & (whole.coverage == 1.0)
    assert pick.sum() > 60
    n = sv.sum(axis=-1)
    mean = np.where(sv[..., None], exp, 0.0).sum(axis=2)[pick] / n[pick][:, None]
    np.testing.assert_allclose(whole.color[pick], mean, atol=1e-5)


@pytest.mark.parametrize("samples", [0, 4])
def test_cube_baseline_agrees_with_raycast(gl_ctx, samples):
    d, v = fisheye_map(96, 96)
    verts, faces, cols = scene_quad()
    # move the quad so that it straddles two cube faces (+Z and +X)
    verts = verts + np.array([1.5, 0.0, 0.0])
    cube = CubeFaceBaseline(gl_ctx, 256, samples, d.astype(np.float32), v)
    cube.set_scene(verts, faces, cols, np.zeros(3))
    cube.render()
    fr = cube.read()
    sd, sv = interpolate_map(d, v, subpixel_offsets(4))
    ref = raycast_render(verts, faces, cols, sd, sv, np.zeros(3))
    full = (ref.coverage == 1.0)
    empty = (ref.coverage == 0.0) & v
    assert full.sum() > 200
    assert np.mean(fr.coverage[full] > 0.99) > 0.98
    assert np.mean(fr.coverage[empty] < 0.01) > 0.98
    err = np.abs(fr.color[full] - ref.color[full]).mean()
    assert err < 0.02, err
    np.testing.assert_allclose(fr.depth[full], ref.depth[full], rtol=5e-3)


@pytest.mark.parametrize("n", [1000, 100_000])
def test_bench_scene_has_about_n_triangles(n):
    from toolkit.bench.scenes import bench_scene

    sc = bench_scene(n)
    assert abs(sc.n_triangles - n) / n < 0.15
    assert sc.faces.max() < len(sc.vertices)
    assert np.isfinite(sc.vertices).all() and (sc.colors >= 0).all() and (sc.colors <= 1).all()
    # spread over all directions: both hemispheres of every axis hold content
    c = sc.vertices.mean(axis=0)
    for ax in range(3):
        assert (sc.vertices[:, ax] > 1).any() and (sc.vertices[:, ax] < -1).any()
    assert np.abs(c).max() < 1.0


@pytest.mark.parametrize("samples", [0, 4])
def test_cube_baseline_hides_the_farther_of_two_overlapping_quads(gl_ctx, samples):
    """Hidden surfaces: a far red quad drawn after a near green one must stay hidden (depth test on)."""
    d, v = fisheye_map(64, 64, fov_deg=90.0)
    vn, fn, _ = scene_quad(z=2.0, half=0.6)
    vf, ff, _ = scene_quad(z=4.0, half=3.0)
    verts = np.concatenate([vn, vf])
    faces = np.concatenate([fn, ff + 4])  # near first, far last: without a depth test the far one wins
    cols = np.concatenate([np.tile([0.0, 1.0, 0.0], (4, 1)), np.tile([1.0, 0.0, 0.0], (4, 1))])
    cb = CubeFaceBaseline(gl_ctx, 128, samples, d.astype(np.float32), v)
    cb.set_scene(verts, faces, cols, np.zeros(3))
    cb.render()
    fr = cb.read()
    centre = (slice(28, 36), slice(28, 36))  # looking down +Z through the near quad
    np.testing.assert_allclose(fr.color[centre], np.broadcast_to([0.0, 1.0, 0.0], (8, 8, 3)), atol=2 / 255)
    gt = raycast_render(verts, faces, cols, d[:, :, None, :], v[:, :, None], np.zeros(3))
    # nearest-sampled depth: off by at most the depth change across half a 128-px face texel
    np.testing.assert_allclose(fr.depth[centre], gt.depth[centre], rtol=2e-3)
