"""The fragment-pipeline backend (toolkit/raster/frag_raster.py) against the compute path and the float64
reference: every content class on an analytic (fisheye) and a baked (mirror-dome) map, a map with a seam
(equirectangular), the inverse lookup and the culling table against their definitions, map changes, and
the fallback rules.

Tolerances: the backend evaluates the same float32 records with the same shader code as the compute
path, so a pixel differs only where the float32 mask sum is added in another order (fixed point here:
|d coverage| <= 2e-6) or two fragments tie on the depth key; colours follow the coverage."""

import numpy as np
import pytest

import raster_helpers as rh
from toolkit.errors import InputError
from toolkit.raster import rasterize_reference
from toolkit.raster.gl_raster import Rasterizer

pytestmark = pytest.mark.gl

EYE = np.array([0.0, 0.0, 1.2])
UP = rh.WORLD_FROM_CAM_X  # fisheye looking along +X (the small_map fixture's, map_fixtures.py)
COV_TOL = 4e-6     # fixed-point mask sum (2^-20 a fragment) against the compute path's float sum; the corner
# model's float32 sums (1 - u1 - u2 - u3 + overlaps: cancelling terms of order 1) differ by a few ulp of 1
# between the two compilations (measured 2.4e-6 at most on the seam test, 2e-6 held with the minimum)
COLOR_TOL = 2e-5
SAME_ID = 0.999    # share of the pixels with the compute path's winner (ties on the depth key aside)


@pytest.fixture(scope="module")
def dome_map():
    from toolkit.bench.cases_raster import mirror_dome_workload

    wl = mirror_dome_workload((128, 72))
    return wl.dirs, wl.valid, wl.eye


def _compare(gl_ctx, dirs, valid, scene, eye, step, cull_back=False):
    with Rasterizer(gl_ctx, dirs, valid, tile=8, backend="compute") as a, \
            Rasterizer(gl_ctx, dirs, valid, tile=8, backend="fragment") as b:
        fa = a.render(scene, eye, step, "depth", cull_back=cull_back)
        fb = b.render(scene, eye, step, "depth", cull_back=cull_back)
        lists = dict(b.last_lists)
    n = int(valid.sum())
    assert np.abs(fa.coverage - fb.coverage).max() <= COV_TOL
    assert (np.abs(fa.color - fb.color).max(axis=-1) > COLOR_TOL).sum() <= 0.001 * n
    assert (fa.prim_id == fb.prim_id).mean() >= SAME_ID
    both = (fa.coverage > 0) & (fa.prim_id == fb.prim_id)
    assert np.array_equal(fa.depth[both], fb.depth[both])
    for x in (fb.color, fb.coverage, fb.depth):
        assert np.isfinite(x).all()
    assert (fb.coverage > 0).sum() > 0.05 * n  # the content is in view
    return fa, fb, lists


# gpstep (the default step) in the default run; the others compile two more programs each for the demo
# (textures, bump maps: 10-20 s on llvmpipe with a cold shader cache), in the slow set
@pytest.mark.parametrize("step", [pytest.param("bstep", marks=pytest.mark.slow),
                                  pytest.param("pstep", marks=pytest.mark.slow), "gpstep"])
def test_demo_matches_the_compute_path(gl_ctx, demo, small_map, step):
    d, v = small_map
    _, _, lists = _compare(gl_ctx, d, v, demo, EYE, step)
    assert lists["small"] > 0 and lists["big prims"] > 0  # both routes ran


def test_demo_matches_the_float64_reference(gl_ctx, demo, small_map):
    """The compute path's parity test (tests/raster/test_gl_raster.py) with the same tolerances."""
    d, v = small_map
    ref = rasterize_reference(demo, d, v, EYE, step="pstep", hsr="depth")
    with Rasterizer(gl_ctx, d, v, tile=8, backend="fragment") as r:
        g = r.render(demo, EYE, "pstep", "depth", setup="cpu")
        same = rh.same_winner(r, g, ref)
    n = v.sum()
    dc = np.abs(g.coverage - ref.coverage)
    assert np.percentile(dc, 99.9) <= 1e-3 and (dc > 0.05).sum() <= 0.002 * n
    assert (np.abs(g.color - ref.color).max(axis=-1) > 1e-3).sum() <= 0.005 * n
    assert (~same).sum() <= 0.01 * n
    both = (g.coverage > 0.5) & (ref.coverage > 0.5) & same
    rel = np.abs(g.depth[both] - ref.depth[both]) / ref.depth[both]
    assert np.median(rel) <= 1e-6 and rel.max() <= 1e-3


def _classes():
    return ["closed", "soup", "large", "lines+particles"]


@pytest.mark.parametrize("cid", _classes())
@pytest.mark.parametrize("which", ["fisheye", "dome"])
def test_content_classes_match_the_compute_path(gl_ctx, dome_map, cid, which):
    from toolkit.bench.content_scenes import make_content
    from toolkit.projection import parse_model, perspective_map

    if which == "fisheye":
        d, v = perspective_map(parse_model("fisheye:fov=180"), (128, 72))
        eye = np.zeros(3)
    else:
        d, v, eye = dome_map
    sizes = {"triangles": 3000, "lines": 300, "particles": 1500}
    c = make_content(cid, eye, d, v, sizes=sizes)
    _compare(gl_ctx, d, v, c.scene, eye, "gpstep", cull_back=c.cull_back)


def test_a_seam_and_the_map_border_lose_no_fragment(gl_ctx, rng):
    """Equirectangular 360 x 180: the grid cells across the seam are not drawn into the lookup, so
    primitives across it go to their tiles; the result is the compute path's."""
    from toolkit.bench.content_scenes import soup_arrays
    from toolkit.raster import Material, Mesh, Scene

    d, v = rh.MapMaker(rh.equirect_dirs, (96, 48)).map()
    arr = soup_arrays(2000, np.zeros(3), edge_m=0.6, seed=3)
    scene = Scene(meshes=[Mesh(arr.vertices, arr.faces, colors=arr.colors)], materials=[Material()])
    _compare(gl_ctx, d, v, scene, np.zeros(3), "pstep")


def test_inverse_lookup_returns_the_pixel_of_a_direction(gl_ctx, small_map):
    from toolkit.raster.frag_lookup import lookup_numpy

    d, v = small_map
    with Rasterizer(gl_ctx, d, v, tile=8, backend="fragment") as r:
        atlas = r._frag.lookup.read()
        F = r._frag.lookup.face
    ys, xs = np.nonzero(v)
    px, ok = lookup_numpy(atlas, F, d[ys, xs])
    assert ok.mean() > 0.9  # all but the rim
    err = np.hypot(px[ok, 0] - (xs[ok] + 0.5), px[ok, 1] - (ys[ok] + 0.5))
    assert np.percentile(err, 99) < 0.05 and err.max() < 0.25
    # a direction the map does not see is never reliable
    back = -d[ys, xs][np.einsum("ij,j->i", d[ys, xs], UP[:, 2]) > 0.99]  # behind the 200-degree fisheye
    if len(back):
        assert not lookup_numpy(atlas, F, back)[1].any()


def test_cull_table_is_a_lower_bound_of_the_distance_to_the_tiles(rng):
    from toolkit.raster.frag_lookup import CULL_FACE, cull_table

    axes = rng.normal(size=(40, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    cones = np.zeros((40, 2, 4))
    cones[:, 0, :3], cones[:, 0, 3] = axes, rng.uniform(0.01, 0.2, 40)
    cones[::7, 0, 3] = -1.0  # tiles without a valid pixel
    tab = cull_table(cones, CULL_FACE)
    q = rng.normal(size=(20000, 3))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    live = cones[:, 0, 3] >= 0
    true = (np.arccos(np.clip(q @ axes[live].T, -1, 1)) - cones[live, 0, 3]).min(axis=1)
    a = np.abs(q)
    m = np.where((a[:, 0] >= a[:, 1]) & (a[:, 0] >= a[:, 2]), 0, np.where(a[:, 1] >= a[:, 2], 1, 2))
    n = np.arange(len(q))
    dm = q[n, m]
    f = 2 * m + (dm < 0)
    s = np.where(dm < 0, -1.0, 1.0)
    uv = np.stack([q[n, (m + 1) % 3], q[n, (m + 2) % 3]], axis=1) / (s * dm)[:, None]
    t = np.clip(np.floor((uv * 0.5 + 0.5) * CULL_FACE).astype(int), 0, CULL_FACE - 1)
    val = tab[(f // 3) * CULL_FACE + t[:, 1], (f % 3) * CULL_FACE + t[:, 0]]
    assert np.all(val <= np.maximum(true, 0.0) + 1e-6)
    assert (val > 0).mean() > 0.3  # it culls


def test_set_map_and_set_map_texture_give_the_frame_of_a_new_rasterizer(gl_ctx, demo, small_map):
    d, v = small_map
    d2, v2 = rh.MapMaker(rh.fisheye_dirs, (96, 72), fov_deg=160.0, rot=UP).map()
    with Rasterizer(gl_ctx, d, v, tile=8, backend="fragment") as r, \
            Rasterizer(gl_ctx, d2, v2, tile=8, backend="fragment") as fresh:
        r.render(demo, EYE, "gpstep")
        r.set_map(d2, v2)
        a = r.render(demo, EYE, "gpstep")
        b = fresh.render(demo, EYE, "gpstep")
        np.testing.assert_array_equal(a.coverage, b.coverage)
        np.testing.assert_array_equal(a.color, b.color)
        mp = np.concatenate([d, v[..., None]], axis=-1).astype(np.float32)
        tex = gl_ctx.texture((96, 72), 4, mp.tobytes(), dtype="f4")
        r.set_map_texture(tex)
        c = r.render(demo, EYE, "gpstep")
        tex.release()
        with Rasterizer(gl_ctx, d, v, tile=8, backend="fragment") as first:
            e = first.render(demo, EYE, "gpstep")
        np.testing.assert_array_equal(c.coverage, e.coverage)


def test_frames_alternating_with_compute_frames_stay_exact(gl_ctx, demo, small_map):
    """A front-to-back frame falls back to the compute path (default backend); the next fragment frame
    clears what it wrote; an empty scene leaves nothing behind."""
    from toolkit.raster import Scene

    d, v = small_map
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        r.backend = "fragment"
        from toolkit.raster.frag_raster import FragmentBackend

        r._frag = FragmentBackend(r)
        r._frag.map_changed()
        a = r.render(demo, EYE, "pstep")
        r.render(demo, EYE + 0.3, "pstep", "front-to-back")
        b = r.render(demo, EYE, "pstep")
        np.testing.assert_array_equal(a.coverage, b.coverage)
        np.testing.assert_array_equal(a.color, b.color)
        empty = r.render(Scene(meshes=[], materials=demo.materials), EYE, "pstep")
        assert empty.coverage.max() == 0 and (empty.prim_id == -1).all()


def test_the_explicit_backend_refuses_what_it_cannot_do(gl_ctx, demo, small_map):
    d, v = small_map
    with pytest.raises(InputError, match="backend"):
        Rasterizer(gl_ctx, d, v, backend="cuda")
    with pytest.raises(InputError, match="supersample"):
        Rasterizer(gl_ctx, d, v, backend="fragment", supersample=2)
    with Rasterizer(gl_ctx, d, v, tile=8, backend="fragment") as r:
        with pytest.raises(InputError, match="front-to-back"):
            r.render(demo, EYE, "pstep", "front-to-back")


@pytest.mark.parametrize("which", ["equirect", "fisheye", "dome"])
def test_random_triangles_of_every_size_lose_no_fragment(gl_ctx, dome_map, which):
    """Stress: two-sided triangles from under a pixel to tens of degrees, anywhere on the sphere (the
    poles and the seam of the equirectangular map, the rim of the fisheye, the baked dome's dense and
    sparse regions): footprints, their non-linearity bound and the tile route together miss nothing."""
    from toolkit.projection import parse_model, perspective_map
    from toolkit.raster import Material, Mesh, Scene

    if which == "equirect":
        d, v = rh.MapMaker(rh.equirect_dirs, (160, 80)).map()
        eye = np.zeros(3)
    elif which == "fisheye":
        d, v = perspective_map(parse_model("fisheye:fov=180"), (160, 90))
        eye = np.zeros(3)
    else:
        d, v, eye = dome_map
    rng = np.random.default_rng(11)
    n = 600
    c = rng.normal(size=(n, 3))
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    size = np.exp(rng.uniform(np.log(0.003), np.log(0.8), n))  # radians
    off = rng.normal(size=(n, 3, 3)) * size[:, None, None]
    dist = rng.uniform(2.0, 8.0, n)
    verts = (eye + (c[:, None, :] + off) * dist[:, None, None]).reshape(-1, 3)
    faces = np.arange(3 * n).reshape(n, 3)
    cols = rng.uniform(0.2, 1.0, (3 * n, 3))
    scene = Scene(meshes=[Mesh(verts, faces, colors=cols)], materials=[Material()])
    for step in ("pstep", "gpstep"):
        _compare(gl_ctx, d, v, scene, eye, step)


def test_a_fragment_frame_leaves_the_context_to_the_other_passes(gl_ctx, demo, small_map):
    """The backend's depth test GREATER (resolve) and blending (lookup) must not leak: a GL view drawn
    after a fragment frame in the same context (the benchmark's round robin) keeps the nearest surface."""
    from toolkit.bench.baselines import RectilinearView

    d, v = small_map
    with Rasterizer(gl_ctx, d, v, tile=8, backend="fragment") as r:
        r.render(demo, EYE, "gpstep")
    view = RectilinearView(gl_ctx, (32, 24), 90.0)
    near = [[-1.0, -1.0, 2.0], [1.0, -1.0, 2.0], [0.0, 1.0, 2.0]]
    far = [[-3.0, -3.0, 5.0], [3.0, -3.0, 5.0], [0.0, 3.0, 5.0]]
    view.set_scene(np.array(far + near), np.array([[0, 1, 2], [3, 4, 5]]), np.ones((6, 3)), np.zeros(3))
    f = view.render()
    view.release()
    assert f.depth[12, 16] == pytest.approx(2.0, rel=2e-2)
