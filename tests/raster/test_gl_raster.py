"""The GL compute rasterizer against the float64 reference (parity), binning, watertightness, hard cases."""

import numpy as np
import pytest

import raster_helpers as rh
from tolerances import EDGE_COVERAGE_MEAN, WATERTIGHT_COVERAGE
from toolkit.raster import Mesh, Particles, Scene, load_scene, rasterize_reference
from toolkit.raster.binning import coarse_lists, cone_cap_overlap, merge_cones, prim_bins, tile_cones
from toolkit.raster.gl_raster import Rasterizer, pack_primitives, rasterize
from toolkit.raster.primitives import build_primitives
from toolkit.raster.reference import candidate_pairs
from toolkit.raster.steps import delta_texture, map_derivatives

pytestmark = pytest.mark.gl

EYE = np.array([0.0, 0.0, 1.2])
UP = rh.WORLD_FROM_CAM_X  # fisheye looking along +X (the small_map fixture's, map_fixtures.py)
# float32 vs float64: coverage of pstep/gpstep ramps, relative depth
COV_F32 = 1e-3  # (the cap test of small caps loses most: cos of a tiny radius in float32)
DEPTH_F32 = 1e-5


@pytest.mark.parametrize("kind", ["eq3a", "grad"])
def test_map_prep_parity(gl_ctx, small_map, kind):
    d, v = small_map
    with Rasterizer(gl_ctx, d, v, tile=8, delta_kind=kind) as r:
        dx, dy, dl = r.derivatives()
    ndx, ndy = map_derivatives(d, v)
    nd = delta_texture(d, v, kind=kind)
    assert np.abs(dx - ndx).max() < 1e-6 and np.abs(dy - ndy).max() < 1e-6
    ok = nd > 0
    np.testing.assert_allclose(dl[ok], nd[ok], rtol=1e-4)
    assert np.all(dl[~ok] == 0)


# Each (step, hsr, setup) is its own compiled program for the demo scene (particles, lines, textures),
# and on llvmpipe the front-to-back and sum programs take minutes to compile on a fresh machine
# (measured: 191 s for the first front-to-back frame, 0.3 s for the next, on the shared VM; the
# baseline run spent 1260 s on the three sum cases). The default run keeps front-to-back with pstep;
# the sum mode's default-run checks are on smaller scenes (test_primitives.py, the hard cases below);
# the slow set runs every case.
def _parity_params():
    for hsr, setup in [("depth", "cpu"), ("depth", "gpu"), ("front-to-back", "auto"), ("sum", "auto")]:
        for step in ("bstep", "pstep", "gpstep"):
            slow = hsr == "sum" or (setup == "auto" and step != "pstep")
            marks = [pytest.mark.slow] if slow else []
            yield pytest.param(step, hsr, setup, marks=marks, id=f"{hsr}-{setup}-{step}")


@pytest.mark.parametrize("step,hsr,setup", list(_parity_params()))
def test_parity_with_reference(gl_ctx, demo, small_map, step, hsr, setup):
    d, v = small_map
    ref = rasterize_reference(demo, d, v, EYE, step=step, hsr=hsr)
    with Rasterizer(gl_ctx, d, v, tile=8, coarse=2) as r:
        g = r.render(demo, EYE, step, hsr, setup=setup)
        same = rh.same_winner(r, g, ref)
    assert (g.prims is None) == (setup == "gpu")  # auto: the CPU in the front-to-back and sum modes
    n = v.sum()
    dc = np.abs(g.coverage - ref.coverage)
    if step == "bstep":
        assert (dc > 0).sum() <= 0.002 * n  # pixel centres exactly on an edge may flip in float32
    else:
        # internal mesh edges are tested hard under pstep/gpstep too: a pixel centre exactly on one
        # (|g| ~ 1e-16) may go to the other triangle in float32, whose boundary ramps differ
        assert np.percentile(dc, 99.9) <= COV_F32 and (dc > 0.05).sum() <= 0.002 * n
    dcol = np.abs(g.color - ref.color).max(axis=-1)
    assert (dcol > 1e-3).sum() <= 0.005 * n
    both = (g.coverage > 0.5) & (ref.coverage > 0.5) & same
    assert both.sum() > 0.5 * n
    rel = np.abs(g.depth[both] - ref.depth[both]) / ref.depth[both]
    assert np.median(rel) <= DEPTH_F32 / 10 and np.percentile(rel, 99) <= 10 * DEPTH_F32 and rel.max() <= 1e-3  # weighted means at shared edges
    assert (~same).sum() <= 0.01 * n
    for a in (g.color, g.coverage, g.depth):
        assert np.isfinite(a).all()


def test_tile_sizes_and_reuse_give_the_same_frame_depth(gl_ctx, demo, small_map):
    """The default-run twin of the slow front-to-back test below: the depth mode (GPU set-up)."""
    d, v = small_map
    with Rasterizer(gl_ctx, d, v, tile=16, coarse=4) as a, Rasterizer(gl_ctx, d, v, tile=8, coarse=2) as b:
        fa = a.render(demo, EYE, "pstep", "depth")
        a.render(demo, EYE + 0.5, "pstep", "depth")  # another frame in between
        fa2 = a.render(demo, EYE, "pstep", "depth")
        fb = b.render(demo, EYE, "pstep", "depth")
    np.testing.assert_array_equal(fa.coverage, fa2.coverage)
    np.testing.assert_array_equal(fa.color, fa2.color)
    assert np.abs(fa.coverage - fb.coverage).max() <= 1e-6
    assert np.abs(fa.color - fb.color).max() <= 1e-5
    assert fa.coverage.max() == pytest.approx(1.0) and (fa.coverage > 0).mean() > 0.2


@pytest.mark.slow  # 818 s in the baseline run (two front-to-back programs to compile, tile 4)
def test_tile_sizes_and_reuse_give_the_same_frame(gl_ctx, demo, small_map):
    d, v = small_map
    with Rasterizer(gl_ctx, d, v, tile=16, coarse=4) as a, Rasterizer(gl_ctx, d, v, tile=4, coarse=2) as b:
        fa = a.render(demo, EYE, "pstep", "front-to-back")
        a.render(demo, EYE + 0.5, "pstep", "front-to-back")  # another frame in between
        fa2 = a.render(demo, EYE, "pstep", "front-to-back")
        fb = b.render(demo, EYE, "pstep", "front-to-back")
    np.testing.assert_array_equal(fa.coverage, fa2.coverage)
    assert np.abs(fa.coverage - fb.coverage).max() <= 1e-6
    assert np.abs(fa.color - fb.color).max() <= 1e-5


def test_tile_cones_are_conservative(demo, small_map):
    """Every (tile, primitive) pair with a non-zero mask somewhere in the tile passes the cone test."""
    d, v = small_map
    dgx, dgy = map_derivatives(d, v)
    cones = tile_cones(d, v, 8, dgx, dgy)
    ty, tx = cones.shape[:2]
    ref = rasterize_reference(demo, d, v, EYE, hsr="sum")
    prims = ref.prims
    px_ang = np.sqrt(np.maximum((dgx ** 2).sum(-1), (dgy ** 2).sum(-1)))
    pi, pv = candidate_pairs(prims, d[v], px_ang.max() * 4.5)
    from toolkit.raster.fragments import evaluate

    vidx = np.flatnonzero(v.ravel())
    pix = vidx[pv]
    fr = evaluate(prims, pi, d.reshape(-1, 3)[pix], dgx.reshape(-1, 3)[pix], dgy.reshape(-1, 3)[pix],
                  delta_texture(d, v).ravel()[pix], materials=demo.materials)
    hit = fr["mask"] > 0
    row, col = np.divmod(pix[hit], v.shape[1])
    tiles = (row // 8) * tx + col // 8
    ov = cone_cap_overlap(cones.reshape(-1, 2, 4), prims.cap[:, :3], prim_bins(prims, px_ang.max()))
    offs, idx = coarse_lists(cones.reshape(-1, 2, 4), prims.cap[:, :3], prim_bins(prims, px_ang.max()))
    for t in range(0, ty * tx, 7):  # the float32 lists: ordered, and a superset of the float64 test
        lst = idx[offs[t]:offs[t + 1]]
        assert np.all(np.diff(lst) > 0)
        assert set(np.flatnonzero(ov[t])) <= set(lst.tolist())
    assert ov[tiles, pi[hit]].all()
    # and the cones do cull: far fewer pairs than tiles x primitives
    assert ov.mean() < 0.2
    # every valid direction of a tile lies in its cone
    for (i, j) in [(0, 0), (ty // 2, tx // 2), (ty - 1, tx - 1)]:
        g = d[i * 8:(i + 1) * 8, j * 8:(j + 1) * 8][v[i * 8:(i + 1) * 8, j * 8:(j + 1) * 8]]
        if len(g):
            assert (g @ cones[i, j, 0, :3] >= np.cos(cones[i, j, 0, 3]) - 1e-12).all()


@pytest.mark.parametrize("case", ["fisheye 96x72", "rectilinear 300x300"])
def test_gpu_tile_cones_match_numpy_and_contain_every_direction(gl_ctx, small_map, case):
    """tile_cones.comp (float32, every level, both margins; the coarser levels merged from the finer
    ones) against the float64 numpy twins (tile_cones, merge_cones), and a merged cone against the
    cone of its tile's own pixels: the median is at most 30% wider. The
    300x300 rectilinear map has narrow 256-px top tiles of 65536 pixels: more loop iterations than
    llvmpipe lets one invocation run (65535 in all), which a one-invocation-per-tile shader got wrong."""
    from toolkit.raster.binning import MARGIN_MITER_PX, MARGIN_TIGHT_PX

    if case.startswith("fisheye"):
        d, v = small_map
        tile, coarse, levels = 8, 2, [8, 16, 32, 64, 128]
    else:
        d, v = rh.MapMaker(rh.rectilinear_dirs, (300, 300), fov_deg=60.0).map()
        tile, coarse, levels = 16, 4, [16, 64, 256]
    dgx, dgy = map_derivatives(d, v)
    n_part = 0
    with Rasterizer(gl_ctx, d, v, tile=tile, coarse=coarse) as r:
        assert [lv["px"] for lv in r.levels] == levels
        twin = {}  # the numpy levels: the finest from the pixels, each coarser merged from the one below
        for k, lv in enumerate(r.levels):
            for miter, margin in ((True, MARGIN_MITER_PX), (False, 3.5), ("tight", MARGIN_TIGHT_PX)):
                g = np.frombuffer(lv[("buf", miter)].read(), np.float32).reshape(lv["ny"], lv["nx"], 2, 4)
                n = tile_cones(d, v, lv["px"], dgx, dgy, margin) if k == 0 else merge_cones(twin[k - 1], coarse, margin)
                if miter is True:
                    twin[k] = n
                if k > 0:  # a merged cone (which holds every pixel: below) is not much wider than theirs
                    exact = tile_cones(d, v, lv["px"], dgx, dgy, margin)
                    both = (exact[..., 0, 3] >= 0) & (n[..., 0, 3] < np.pi)
                    loose = 1.0 if not both.any() else np.median(n[..., 1, 3][both] / np.maximum(exact[..., 1, 3][both], 1e-9))
                    assert 1.0 <= loose < 1.3, (lv["px"], loose)
                np.testing.assert_array_equal(g[..., 0, 3] < 0, n[..., 0, 3] < 0)  # empty tiles
                full = n[..., 0, 3] >= np.pi - 1e-9
                np.testing.assert_array_equal(g[..., 0, 3] >= np.pi - 1e-6, full)  # spread tiles
                part = (n[..., 0, 3] >= 0) & ~full
                ga = g[..., 0, :3].astype(np.float64)
                ang = np.arctan2(np.linalg.norm(np.cross(ga, n[..., 0, :3]), axis=-1), np.sum(ga * n[..., 0, :3], -1))
                assert (ang[part] < 1e-5).all()  # the same axes
                n_part += int(part.sum())
                np.testing.assert_allclose(g[..., 0, 3][part], n[..., 0, 3][part], atol=2e-5)
                np.testing.assert_allclose(g[..., 1, 2][part], n[..., 1, 2][part], rtol=1e-4)  # max pixel angle
                # conservative: every valid direction of every tile lies inside the float32 cone
                px = lv["px"]
                for i in range(lv["ny"]):
                    for j in range(lv["nx"]):
                        blk = (slice(i * px, (i + 1) * px), slice(j * px, (j + 1) * px))
                        gg = d[blk][v[blk]]
                        if len(gg) and g[i, j, 0, 3] < np.pi:
                            assert (gg @ g[i, j, 0, :3].astype(np.float64) >= np.cos(g[i, j, 0, 3] - margin * g[i, j, 1, 2])).all()
        assert n_part > 100
        assert r.pixel_angle == pytest.approx(np.sqrt(np.maximum((dgx ** 2).sum(-1), (dgy ** 2).sum(-1))).max(), rel=1e-5)


def test_rasterizers_of_a_context_share_its_programs(gl_ctx, demo, small_map, monkeypatch):
    """A rasterizer made for a new map (what the preview does per --watch save) compiles nothing its
    context has compiled before, so any number of them hold the programs of one; the same frame as
    the first; another context compiles its own."""
    import toolkit.raster.gl_raster as G

    made = []
    real = G.load_shader
    monkeypatch.setattr(G, "load_shader", lambda ctx, name, defines=None: made.append(name) or real(ctx, name, defines))
    d, v = small_map
    with Rasterizer(gl_ctx, d, v) as r:
        first = r.render(demo, np.zeros(3))
    n = len(made)
    for _ in range(3):
        with Rasterizer(gl_ctx, d, v) as r:
            again = r.render(demo, np.zeros(3))
    assert len(made) == n  # nothing compiled again
    np.testing.assert_array_equal(np.asarray(again.color), np.asarray(first.color))
    from toolkit.gl import gl_context

    with gl_context() as other:
        with Rasterizer(other, d, v) as r:
            r.render(demo, np.zeros(3))
        assert len(made) > n and G.context_programs(other) is not G.context_programs(gl_ctx)


def test_set_map_gives_the_frame_of_a_new_rasterizer(gl_ctx, demo, small_map):
    """A dynamic map: set_map on an existing rasterizer == a rasterizer made for the new map."""
    d, v = small_map
    d2, v2 = rh.MapMaker(rh.fisheye_dirs, (96, 72), fov_deg=160.0, rot=UP).map()
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        r.render(demo, EYE, "pstep", "depth")
        times = r.set_map(d2, v2)
        a = r.render(demo, EYE, "pstep", "depth")
        with pytest.raises(Exception, match="new size needs a new Rasterizer"):
            r.set_map(d2[:-1], v2[:-1])
    assert set(times) == {"upload", "gpu"}
    with Rasterizer(gl_ctx, d2, v2, tile=8) as r2:
        b = r2.render(demo, EYE, "pstep", "depth")
    np.testing.assert_array_equal(a.coverage, b.coverage)
    np.testing.assert_array_equal(a.color, b.color)


def test_packing_layout_matches_the_shader():
    sc = load_scene("builtin:demo")
    prims = build_primitives(sc, EYE)
    q = pack_primitives(prims)
    assert q.shape == (len(prims), 16, 4) and q.dtype == np.float32
    np.testing.assert_allclose(q[:, 4, 3], prims.kind)
    np.testing.assert_allclose(q[:, 0], prims.cap, atol=1e-7)
    uv = np.stack([q[:, 8:14, 3][:, 0::2], q[:, 8:14, 3][:, 1::2]], axis=-1)
    np.testing.assert_allclose(uv, prims.uv, atol=1e-6)


def test_gl_watertight_icosphere(gl_ctx):
    d, v = rh.MapMaker(rh.fisheye_dirs, (64, 48), fov_deg=180.0).map()
    V, F = rh.icosphere(5)
    sc = Scene(meshes=[Mesh(V, F)])
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        b = r.render(sc, np.zeros(3), "bstep", "sum")
        f = r.render(sc, np.zeros(3), "pstep", "front-to-back", miter=False)
    np.testing.assert_array_equal(b.coverage[v], 1.0)
    assert np.abs(f.coverage[v] - 1.0).max() <= WATERTIGHT_COVERAGE
    assert np.all(f.coverage[~v] == 0)


def test_gl_edge_coverage_vs_supersampled_raycast(gl_ctx):
    mm = rh.MapMaker(rh.fisheye_dirs, (128, 96), fov_deg=180.0)
    d, v = mm.map()
    V = np.array([[3.0, -2.0, -1.7], [3.0, 2.2, -0.3], [2.5, 0.1, 2.0]])
    ref = rh.supersampled_coverage(mm, V, [[0, 1, 2]], np.zeros(3), n=16)
    edge = (ref > 0) & (ref < 1)
    for step in ("pstep", "gpstep"):
        g = rasterize(gl_ctx, Scene(meshes=[Mesh(V, [[0, 1, 2]])]), d, v, np.zeros(3), step=step, hsr="sum")
        assert np.abs(g.coverage - ref)[edge].mean() <= EDGE_COVERAGE_MEAN
        assert np.abs(g.coverage - ref)[(ref == 0) | (ref == 1)].max() <= 0.5  # ramps stay within a pixel


def test_gl_world_far_from_origin_and_hard_cases(gl_ctx):
    d, v = rh.MapMaker(rh.equirect_dirs, (64, 32)).map()
    tri = np.array([[3.0, -2.0, -1.7], [3.0, 2.2, -0.3], [2.5, 0.1, 2.0]])
    off = np.array([1e6, 1e6, -1e6])
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        a = r.render(Scene(meshes=[Mesh(tri, [[0, 1, 2]])]), np.zeros(3))
        b = r.render(Scene(meshes=[Mesh(tri + off, [[0, 1, 2]])]), off)
        assert np.abs(a.coverage - b.coverage).max() <= COV_F32
        assert np.abs(a.depth - b.depth).max() <= 1e-4
        hard = Scene(meshes=[Mesh(np.array([[1e-9, 1e-9, -1e-9], [3.0, 1.0, -1.0], [3.0, -1.0, -1.0]]), [[0, 1, 2]]),
                             Mesh(-tri, [[0, 2, 1]])],
                     particles=[Particles([[0.1, 0.0, 0.0]], [1.0])])
        for hsr in ("depth", "front-to-back"):
            h = r.render(hard, np.zeros(3), "pstep", hsr)
            ref = rasterize_reference(hard, d, v, np.zeros(3), hsr=hsr)
            for x in (h.color, h.coverage, h.depth):
                assert np.isfinite(x).all()
            np.testing.assert_allclose(h.coverage, 1.0, atol=1e-6)  # the eye is inside the particle
            assert np.abs(h.depth - ref.depth).max() <= 1e-4


@pytest.mark.parametrize("what", ["lines", "particles", "empty", "no-valid-pixel"])
def test_gl_specialized_scenes(gl_ctx, what):
    from toolkit.raster import Lines

    d, v = rh.MapMaker(rh.rectilinear_dirs, (40, 30), fov_deg=90.0).map()
    if what == "no-valid-pixel":
        v = np.zeros_like(v)
    seg = np.array([[[3.0, -2.0, -0.5], [3.0, 2.0, 0.7]], [[3.0, 0.0, -1.0], [2.0, 0.5, 1.0]]])
    sc = {"lines": Scene(lines=[Lines(seg, width_px=2.0)]),
          "particles": Scene(particles=[Particles([[3.0, 0.2, 0.1], [5.0, -1.0, 0.5]], [0.5, 0.3])]),
          "empty": Scene(), "no-valid-pixel": Scene(particles=[Particles([[3.0, 0.2, 0.1]], [0.5])])}[what]
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        for step in ("bstep", "pstep", "gpstep"):
            g = r.render(sc, np.zeros(3), step, "front-to-back")
            ref = rasterize_reference(sc, d, v, np.zeros(3), step=step, hsr="front-to-back")
            dc = np.abs(g.coverage - ref.coverage)
            assert (dc > COV_F32).sum() <= 2, (what, step)
            assert np.isfinite(g.depth).all()
            if what in ("empty", "no-valid-pixel"):
                assert g.coverage.max() == 0 and (g.prim_id == -1).all()
            else:
                assert g.coverage.sum() > 10


@pytest.mark.parametrize("n", [2, 3])
def test_gpu_box_resolve_equals_the_numpy_box_filter_of_the_subpixel_frame(gl_ctx, n):
    """The GPU resolve (resolve.comp) of a supersampled frame equals box_resolve applied to the same
    sub-pixel frame read back whole: colour, coverage, depth (mean over covered sub-samples),
    prim id and barycentrics (the largest-coverage sub-sample), with invalid sub-samples (the
    fisheye's corners) left out."""
    from toolkit.raster.result import box_resolve

    mm = rh.MapMaker(rh.fisheye_dirs, (40, 30), fov_deg=180.0)
    d, v = mm.map()
    hi = rh.MapMaker(rh.fisheye_dirs, (40 * n, 30 * n), fov_deg=180.0).map()
    assert not hi[1].all()  # the corners are invalid sub-samples
    V = np.array([[3.0, -2.0, -1.7], [3.0, 2.2, -0.3], [2.5, 0.1, 2.0],
                  [2.0, -1.0, -3.0], [2.2, 1.5, 1.0], [1.5, -3.5, 1.5]])
    cols = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [1.0, 1, 0], [0, 1.0, 1], [1.0, 0, 1]])
    sc = Scene(meshes=[Mesh(V, [[0, 1, 2], [3, 4, 5]], colors=cols)])
    with Rasterizer(gl_ctx, d, v, tile=8, supersample=n, subpixel_map=hi) as r:
        g = r.render(sc, np.zeros(3), "pstep", "depth")
    with Rasterizer(gl_ctx, hi[0], hi[1], tile=8) as r:
        raw = r.render(sc, np.zeros(3), "pstep", "depth")
    ref = box_resolve(raw, hi[1], n)
    assert g.coverage.shape == v.shape and 0 < (g.coverage > 0).sum() < v.sum()
    assert ((g.coverage > 0) & (g.coverage < 1)).sum() > 20  # edge pixels: partial blocks are exercised
    np.testing.assert_allclose(g.coverage, ref.coverage, atol=1e-6)
    np.testing.assert_allclose(g.color, ref.color, atol=1e-6)
    np.testing.assert_allclose(g.depth, ref.depth, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(g.prim_id, ref.prim_id)
    np.testing.assert_allclose(g.bary, ref.bary, atol=1e-6)


def test_supersampling_matches_the_reference_on_the_subpixel_map_and_is_more_accurate(gl_ctx):
    """ss2: the GL frame equals the float64 reference rasterized into the 2x map and box-filtered,
    and its edge error against a 16x16 ray cast is below single-sample pstep's."""
    from toolkit.raster.result import box_resolve

    mm = rh.MapMaker(rh.fisheye_dirs, (64, 48), fov_deg=180.0)
    d, v = mm.map()
    V = np.array([[3.0, -2.0, -1.7], [3.0, 2.2, -0.3], [2.5, 0.1, 2.0]])
    sc = Scene(meshes=[Mesh(V, [[0, 1, 2]])])
    ref16 = rh.supersampled_coverage(mm, V, [[0, 1, 2]], np.zeros(3), n=16)
    edge = (ref16 > 0) & (ref16 < 1)
    hi = rh.MapMaker(rh.fisheye_dirs, (128, 96), fov_deg=180.0).map()  # the model's own sub-pixel centres
    with Rasterizer(gl_ctx, d, v, tile=8, supersample=2, subpixel_map=hi) as r:
        g = r.render(sc, np.zeros(3), "pstep", "depth")
    assert g.coverage.shape == v.shape and g.color.shape == v.shape + (3,) and g.prim_id.shape == v.shape
    ref = box_resolve(rasterize_reference(sc, hi[0], hi[1], np.zeros(3), step="pstep", hsr="depth"), hi[1], 2)
    np.testing.assert_allclose(g.coverage, ref.coverage, atol=COV_F32)
    one = rasterize(gl_ctx, sc, d, v, np.zeros(3), step="pstep", hsr="depth")
    e_ss = np.abs(g.coverage - ref16)[edge].mean()
    e_1 = np.abs(one.coverage - ref16)[edge].mean()
    assert e_ss < 0.8 * e_1, (e_ss, e_1)
    inside = (ref16 == 1) & (g.coverage == 1)
    np.testing.assert_allclose(g.depth[inside], one.depth[inside], rtol=1e-3)  # mean of sub-sample depths
    assert np.all(g.prim_id[ref16 == 1] == 0) and np.all(g.coverage[ref16 == 0] == 0)
    # without an exact sub-pixel map the map is interpolated bilinearly (maps with no model)
    with Rasterizer(gl_ctx, d, v, tile=8, supersample=2) as r:
        gb = r.render(sc, np.zeros(3), "pstep", "depth")
    assert np.abs(gb.coverage - ref16)[edge].mean() < e_1
    with pytest.raises(Exception, match="supersample 5"):
        Rasterizer(gl_ctx, d, v, supersample=5)


def test_supersampled_map_blocks_are_subpixel_grids():
    from toolkit.raster.map_input import supersampled_map

    mm = rh.MapMaker(rh.fisheye_dirs, (16, 12), fov_deg=120.0)
    d, v = mm.map()
    hi_exact = rh.MapMaker(rh.fisheye_dirs, (32, 24), fov_deg=120.0).map()
    dh, vh = supersampled_map(d, v, 2)
    assert dh.shape == (24, 32, 3) and vh.shape == (24, 32)
    from toolkit.raster.map_input import interpolate_dirs

    g = (np.arange(2) + 0.5) / 2 - 0.5
    X, Y = np.meshgrid((np.arange(16)[:, None] + g).ravel(), (np.arange(12)[:, None] + g).ravel())
    inner = interpolate_dirs(d, v, X, Y)[1]  # sub-samples whose four bilinear neighbours are valid
    both = vh & hi_exact[1] & inner
    ang = np.arccos(np.clip(np.sum(dh[both] * hi_exact[0][both], axis=-1), -1, 1))
    assert both.sum() > 300 and ang.max() < 2e-3  # bilinear in a smooth map: near the model's sub-pixel directions
    rim = vh & ~inner  # the rim takes the pixel's own direction
    assert rim.any()
    np.testing.assert_array_equal(dh[rim], np.repeat(np.repeat(d, 2, 0), 2, 1)[rim])
    assert np.all(dh[~vh] == 0) and np.isfinite(dh).all()
    # every valid pixel keeps its 2 x 2 samples (at the rim: the pixel's own direction)
    np.testing.assert_array_equal(vh, np.repeat(np.repeat(v, 2, 0), 2, 1))
    np.testing.assert_allclose(np.linalg.norm(dh[vh], axis=-1), 1.0, atol=1e-12)
    np.testing.assert_array_equal(supersampled_map(d, v, 1)[0], d)


def test_long_tile_lists_are_binned_finer_on_the_cpu(gl_ctx, demo, small_map, monkeypatch):
    """llvmpipe runs at most 65535 loop iterations per invocation: lists longer than LOOP_LIMIT are
    binned on the CPU one level finer (same frame), and an unsplittable one is a clear error."""
    import toolkit.raster.gl_raster as glr

    d, v = small_map
    with Rasterizer(gl_ctx, d, v, tile=8, coarse=2) as r:
        want = r.render(demo, EYE, "pstep", "depth")
        prims = r.render(demo, EYE, "pstep", "depth", setup="cpu").prims
        top_max = max(int(np.diff(coarse_lists(r._level_cones(len(r.levels) - 1, True), prims.cap[:, :3],
                                               prim_bins(prims, r.pixel_angle))[0]).max()), 1)
        monkeypatch.setattr(glr, "LOOP_LIMIT", top_max // 3)
        got = r.render(demo, EYE, "pstep", "depth")
        np.testing.assert_array_equal(got.coverage, want.coverage)
        np.testing.assert_array_equal(got.color, want.color)
        monkeypatch.setattr(glr, "LOOP_LIMIT", 1)
        with pytest.raises(Exception, match="overlap one 8-px tile"):
            r.render(demo, EYE, "pstep", "depth")


def test_a_non_finite_map_direction_is_an_invalid_pixel(gl_ctx, demo, small_map):
    d, v = small_map
    d = d.copy()
    bad = (30, 40)
    assert v[bad]
    d[bad] = np.nan
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        assert not r.valid[bad] and r.valid.sum() == v.sum() - 1
        res = r.render(demo, EYE, "pstep", "depth")
    assert np.isfinite(res.color).all() and np.isfinite(res.coverage).all() and np.isfinite(res.depth).all()
    assert res.coverage[bad] == 0 and res.prim_id[bad] == -1


@pytest.mark.parametrize("hsr, step", [("depth", "bstep"), ("depth", "pstep"), ("depth", "gpstep"),
                                       ("front-to-back", "pstep")])
def test_edge_binning_and_chunked_passes_change_no_pixel(gl_ctx, demo, small_map, monkeypatch, hsr, step):
    """The finest level's edge test (with the ramp margin on every edge, and on the ramped edges only)
    only drops (tile, triangle) pairs that cannot touch a pixel, and carrying the state between raster
    passes of CHUNK primitives is exact: the frame does not change with either (CHUNK 4: up to dozens
    of passes per tile, 16, and 32 the default)."""
    import toolkit.raster.gl_raster as glr

    d, v = small_map
    frames, pairs = {}, {}
    with Rasterizer(gl_ctx, d, v, tile=8, coarse=2) as r:
        for edge, hard, corner, chunk in ((False, False, False, 16), (True, False, False, 16),
                                          (True, True, False, 16), (True, True, True, 16), (True, True, True, 4),
                                          (True, True, True, 32)):
            monkeypatch.setattr(glr, "EDGE_TEST", edge)
            monkeypatch.setattr(glr, "HARD_EDGES", hard)
            monkeypatch.setattr(glr, "CORNER_TEST", corner)
            monkeypatch.setattr(glr, "CHUNK", chunk)
            f = r.render(demo, EYE, step, hsr)
            key = (edge, hard, corner, chunk)
            frames[key] = (f.coverage.copy(), f.color.copy(), f.depth.copy(), f.prim_id.copy())
            rec = np.frombuffer(r._bufs[f"rec{len(r.levels) - 1}"].read(), np.int32).reshape(-1, 2)[:r.n_tiles]
            pairs[key] = int(rec[:, 1].sum())
            if chunk == 4:
                assert rec[:, 1].max() > 8 * chunk  # many passes for some tiles
    assert pairs[True, False, False, 16] < 0.95 * pairs[False, False, False, 16]
    assert pairs[True, True, False, 16] < 0.95 * pairs[True, False, False, 16]  # the hard edges' cones drop more
    assert pairs[True, True, True, 16] < 0.95 * pairs[True, True, False, 16]  # and their corner bounds more
    for key in list(frames)[1:]:
        for a, b in zip(frames[False, False, False, 16], frames[key]):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("step", ["bstep", "pstep", "gpstep"])
def test_edge_binning_changes_no_pixel_in_the_hard_cases(gl_ctx, monkeypatch, rng, step):
    """The finest level's tests (hard edges, corner bounds, tile edge planes) against the frame without
    them, on the hard cases: a closed icosphere around the eye (triangles around and behind it), a
    random triangulated sphere crossing the view, slivers, an edge-on face, a vertex at the eye, and
    a baked-like map (warped, with noise) besides the analytic one."""
    import toolkit.raster.gl_raster as glr

    V1, F1 = rh.icosphere(3, radius=30.0)
    V2, F2 = rh.random_sphere(300, rng, radius=1.5, center=(0.3, -0.2, 3.0))
    extra = np.array([[0.0, 0.0, 0.0], [1.0, 0.2, 2.1], [0.7, -0.4, 2.5],  # a vertex at the eye
                      [2.0, 0.0, 2.5], [2.0, 1e-7, 2.5], [2.5, 1.0, 1.5],  # a sliver
                      [-1.0, 0.0, 0.0], [-2.0, 1.0, 0.0], [-3.0, -1.0, 0.0]])  # the eye in its plane
    sc = Scene(meshes=[Mesh(V1, F1, colors=rng.random((len(V1), 3))), Mesh(V2, F2, colors=rng.random((len(V2), 3))),
                       Mesh(extra, np.arange(9).reshape(3, 3), colors=rng.random((9, 3)))])
    d0, v0 = rh.MapMaker(rh.fisheye_dirs, (80, 60), fov_deg=200.0).map()
    ys, xs = np.mgrid[0:60, 0:80]
    warp = d0 + 0.03 * np.stack([np.sin(xs / 9.0), np.cos(ys / 6.0), np.sin((xs + ys) / 11.0)], -1)
    warp += 1e-3 * rng.normal(size=warp.shape)
    warp /= np.linalg.norm(warp, axis=-1, keepdims=True)
    for d, v in ((d0, v0), (warp, v0)):
        frames = {}
        with Rasterizer(gl_ctx, d, v, tile=8) as r:
            for key in ((False, False, False), (True, True, False), (True, True, True)):
                monkeypatch.setattr(glr, "EDGE_TEST", key[0])
                monkeypatch.setattr(glr, "HARD_EDGES", key[1])
                monkeypatch.setattr(glr, "CORNER_TEST", key[2])
                f = r.render(sc, np.zeros(3), step, "depth")
                frames[key] = (f.coverage.copy(), f.color.copy(), f.depth.copy(), f.prim_id.copy())
        assert frames[False, False, False][0].sum() > 0.9 * v.sum()  # the icosphere covers the view
        for key in ((True, True, False), (True, True, True)):
            for a, b in zip(frames[False, False, False], frames[key]):
                np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("step", ["bstep", "pstep", "gpstep"])
def test_edge_binning_is_conservative_and_matches_its_twin(demo, small_map, step):
    """Every (tile, triangle) pair with a non-zero mask in the tile passes the edge test (numpy twin of
    the finest binning level's test: the ramp margin on every edge, and on the ramped edges only), and
    the test drops pairs the cap test keeps, the ramped-edges-only test more."""
    from toolkit.raster.binning import (MARGIN_MITER_PX, cone_edge_overlap, corner_edge_overlap, tile_corners,
                                        tile_plane_apart)
    from toolkit.raster.fragments import evaluate
    from toolkit.raster.primitives import TRI

    d, v = small_map
    dgx, dgy = map_derivatives(d, v)
    cones = tile_cones(d, v, 8, dgx, dgy, margin_px=MARGIN_MITER_PX).reshape(-1, 2, 4)  # as the GL path
    prims = rasterize_reference(demo, d, v, EYE, hsr="sum").prims
    px_ang = np.sqrt(np.maximum((dgx ** 2).sum(-1), (dgy ** 2).sum(-1)))
    pi, pv = candidate_pairs(prims, d[v], px_ang.max() * 4.5)
    pix = np.flatnonzero(v.ravel())[pv]
    fr = evaluate(prims, pi, d.reshape(-1, 3)[pix], dgx.reshape(-1, 3)[pix], dgy.reshape(-1, 3)[pix],
                  delta_texture(d, v, kind="grad").ravel()[pix], step=step, materials=demo.materials)
    hit = (fr["mask"] > 0) & (prims.kind[pi] == TRI)
    assert hit.sum() > 1000
    row, col = np.divmod(pix[hit], v.shape[1])
    tiles = (row // 8) * (-(-v.shape[1] // 8)) + col // 8
    edge = cone_edge_overlap(cones, prims.n)
    hard = cone_edge_overlap(cones, prims.n, prims.soft, MARGIN_MITER_PX, all_hard=step == "bstep")
    assert edge[tiles, pi[hit]].all() and hard[tiles, pi[hit]].all()
    assert not (hard & ~edge).any()
    tc = tile_corners(d, v, 8)
    corner = corner_edge_overlap(tc, prims.n, prims.soft, all_hard=step == "bstep")
    corner &= ~tile_plane_apart(tc, prims.n, prims.soft, all_hard=step == "bstep")
    assert corner[tiles, pi[hit]].all()
    cap = cone_cap_overlap(cones, prims.cap[:, :3], prim_bins(prims, px_ang.max()))
    tri = prims.kind == TRI
    kept, kept_hard = (cap & edge)[:, tri].sum(), (cap & hard)[:, tri].sum()
    kept_corner = (cap & hard & corner)[:, tri].sum()
    assert kept < 0.95 * cap[:, tri].sum() and kept_hard < 0.95 * kept and kept_corner < 0.95 * kept_hard


def test_tile_corner_bounds_hold_and_match_the_gpu(gl_ctx, rng):
    """The corner bound of every tile holds for random unit n (G . n <= max_k c_k . n + eps over the
    tile's valid pixels), on an analytic map and on a baked, irregular one (a smooth warp of it plus
    noise), tiles cut by the map's edges included; the GPU's corners (tile_corners.comp) equal the
    numpy twin's to float32."""
    from toolkit.raster.binning import tile_corners

    d0, v0 = rh.MapMaker(rh.fisheye_dirs, (60, 44), fov_deg=200.0).map()
    ys, xs = np.mgrid[0:44, 0:60]
    warp = d0 + 0.05 * np.stack([np.sin(xs / 7.0), np.cos(ys / 5.0), np.sin((xs + ys) / 9.0)], -1)
    warp += 2e-3 * rng.normal(size=warp.shape)
    warp /= np.linalg.norm(warp, axis=-1, keepdims=True)
    n = rng.normal(size=(200, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for d, v in ((d0, v0), (warp, v0)):
        c = tile_corners(d, v, 8)
        tx = -(-v.shape[1] // 8)
        bounded = 0
        for t in range(len(c)):
            y0, x0 = (t // tx) * 8, (t % tx) * 8
            g, vv = d[y0:y0 + 8, x0:x0 + 8][v[y0:y0 + 8, x0:x0 + 8]], c[t]
            if len(g) == 0 or vv[0, 3] >= 8.0:
                continue
            bounded += 1
            assert ((g @ n.T).max(axis=0) <= (vv[:4, :3] @ n.T).max(axis=0) + vv[0, 3]).all()
            planes = vv[4:][vv[4:, 3] > -2.0]
            assert len(planes) == 4 and (g @ planes[:, :3].T >= planes[:, 3]).all()
            if d is d0:  # on a smooth map the corners lie on the planes: L is -eps (the patch's slack)
                assert (planes[:, 3] >= -vv[0, 3] - 1e-9).all()
        assert bounded > 20
        with Rasterizer(gl_ctx, d, v, tile=8) as r:
            gc = np.frombuffer(r.corner_buf.read(), np.float32).reshape(-1, 8, 4)
        np.testing.assert_allclose(gc[:, :4, :3], c[:, :4, :3], atol=1e-6)
        np.testing.assert_allclose(gc[:, 0, 3], c[:, 0, 3], atol=1e-5)
        np.testing.assert_allclose(gc[:, 4:, 3], c[:, 4:, 3], atol=2e-5)
        use = c[:, 4:, 3] > -2.0
        assert use.sum() > 80
        np.testing.assert_allclose(gc[:, 4:, :3][use], c[:, 4:, :3][use], atol=2e-5)


def test_tri_vertices_span_the_triangle_region(rng):
    """The vertex directions of a triangle's region are its corners (for a front-facing triangle seen
    from the origin), and degenerate regions (coplanar normals) give no usable vertices."""
    from toolkit.raster.binning import tri_vertices

    A, B, C = (rng.normal(size=(50, 3)) + np.array([0, 0, 4.0]) for _ in range(3))
    n = np.stack([np.cross(A, B), np.cross(B, C), np.cross(C, A)], axis=1)
    n *= np.sign(np.einsum("pc,pc->p", n[:, 0], C))[:, None, None]  # inner side: the third vertex
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    w, ok = tri_vertices(n)
    assert ok.all()
    unit = lambda x: x / np.linalg.norm(x, axis=-1, keepdims=True)  # noqa: E731
    # w0 = n3 x n1 is vertex A (edges CA and AB), w1 vertex B, w2 vertex C
    np.testing.assert_allclose(w, np.stack([unit(A), unit(B), unit(C)], axis=1), atol=1e-9)
    flat = np.stack([n[:, 0], n[:, 1], n[:, 0] + n[:, 1]], axis=1)
    flat[:, 2] /= np.linalg.norm(flat[:, 2], axis=-1, keepdims=True)
    assert not tri_vertices(flat)[1].any()


def _plan_chunks(plan, counts):
    """tile -> [(k-th dispatch group, first, n, last, kind, program size)] from a raster plan, in dispatch order."""
    seen = {t: [] for t in range(len(counts))}
    for g, (size, ent) in enumerate(plan):
        for tile, slot, first, w in ent.tolist():
            if size == 0:
                assert counts[tile] == 0
                continue
            seen[tile].append((g, first, w & 0xFFFF, w >> 16, -1, size, slot))
    return seen


@pytest.mark.parametrize("chunk", [16, 32])
def test_raster_plan_chunks_every_list_in_order(chunk):
    from toolkit.raster.dispatch import CHUNK_SIZES
    from toolkit.raster.gl_raster import raster_plan

    counts = np.array([0, 3, 16, 17, 40, 5, 9, 0, 70, 1, 2])
    plan, n_slots = raster_plan(counts, chunk)
    assert n_slots == int((counts > chunk).sum())  # the tiles of more than one chunk
    seen = _plan_chunks(plan, counts)
    for t, c in enumerate(counts):  # chunks in order, covering the list once, the last one flagged
        ch = seen[t]
        assert [f for _, f, *_ in ch] == list(range(0, int(c), chunk))
        assert [n for _, _, n, *_ in ch] == [min(chunk, int(c) - f) for f in range(0, int(c), chunk)]
        assert [last for *_, last, _, _, _ in ch] == [0] * (len(ch) - 1) + [1] * bool(ch)
        assert all((slot >= 0) == (c > chunk) for *_, slot in ch)
        # the smallest program that holds each chunk
        assert all(size == min(s for s in (*CHUNK_SIZES, chunk) if s >= n) for _, _, n, _, _, size, _ in ch)
        assert [g for g, *_ in ch] == sorted(g for g, *_ in ch)
    sizes = {t: [size for *_, size, _ in ch] for t, ch in seen.items()}
    assert sizes[9] == [1] and sizes[10] == [2] and sizes[1] == [3] and sizes[5] == [8] and sizes[6] == [12]
    assert sizes[2] == [16]
    if chunk == 32:
        assert sizes[3] == [24] and sizes[4] == [32, 8] and sizes[8] == [32, 32, 8]
    else:
        assert sizes[3] == [16, 1] and sizes[4] == [16, 16, 8]


def test_tiles_a_frame_leaves_empty_are_cleared(gl_ctx, small_map):
    """Only the tiles the previous frame wrote are cleared when a frame leaves them empty: after an
    object moves (or the scene empties), the frame equals a fresh rasterizer's."""
    d, v = small_map
    V, F = rh.icosphere(2, radius=0.6, center=(3.0, 1.0, 1.0))
    near = Scene(meshes=[Mesh(V, F)])
    moved = Scene(meshes=[Mesh(V + np.array([0.0, -2.5, 0.0]), F)])
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        a = r.render(near, EYE, "pstep", "depth")
        assert a.coverage.sum() > 20
        b = r.render(moved, EYE, "pstep", "depth")
        e = r.render(Scene(), EYE, "pstep", "depth")
    with Rasterizer(gl_ctx, d, v, tile=8) as fresh:
        want = fresh.render(moved, EYE, "pstep", "depth")
    assert ((a.coverage > 0) & (want.coverage == 0)).sum() > 20  # pixels the move leaves empty
    for x, y in ((b.coverage, want.coverage), (b.color, want.color), (b.depth, want.depth), (b.prim_id, want.prim_id)):
        np.testing.assert_array_equal(x, y)
    assert e.coverage.max() == 0 and e.color.max() == 0 and (e.prim_id == -1).all()


def _sheared_map(W=96, H=64, shear=0.9):
    """A rectilinear map whose pixel frame is sheared (pixel (x, y) at image-plane (x + shear y, y)):
    ``|grad g|`` of an edge across both axes reaches ``sqrt(1 + shear^2)`` times a pixel angle, the case
    the binning margin's sqrt(2) bound is for."""
    y, x = np.mgrid[0:H, 0:W] + 0.5
    k = 1.0 / (W / 2)
    u, v = (x - W / 2 + shear * (y - H / 2)) * k, (y - H / 2) * k
    d = np.stack([np.ones_like(u), -u, -v], axis=-1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True), np.ones((H, W), bool)


@pytest.mark.parametrize("step", ["pstep", "gpstep"])
@pytest.mark.parametrize("content", ["mixed", "triangles"])
def test_binning_loses_nothing_on_a_sheared_map(gl_ctx, rng, step, content):
    """Small triangles, with lines of 1-4 px and sub-pixel particles or alone, on a sheared map: the GL
    frame (tile lists with the miter margin, MARGIN_MITER_PX; MARGIN_TIGHT_PX for the triangles alone)
    against the float64 reference, which tests every pixel within a wide margin of each cap: no pixel
    with coverage in the reference is lost (a particle lost 0.012 of a pixel with the tight margin)."""
    from toolkit.raster import Lines
    from toolkit.raster.binning import MARGIN_MITER_PX, MARGIN_TIGHT_PX

    d, v = _sheared_map()
    n = 40
    c = np.stack([np.full(n, 3.0), rng.uniform(-1.5, 1.5, n), rng.uniform(-1.0, 1.0, n)], axis=1)
    off = rng.normal(size=(n, 3, 3)) * 0.08
    off[..., 0] = 0.0
    tri = (c[:, None, :] + off).reshape(-1, 3)
    seg = np.stack([c, c + np.stack([np.zeros(n), rng.uniform(-0.8, 0.8, n), rng.uniform(-0.8, 0.8, n)], 1)], 1)
    mesh = Mesh(tri, np.arange(3 * n).reshape(n, 3))
    if content == "mixed":
        scene = Scene(meshes=[mesh],
                      lines=[Lines(seg[i:i + 10], width_px=float(wd)) for i, wd in zip(range(0, n, 10), (1, 2, 3, 4))],
                      particles=[Particles(c[:20] + [0.0, 0.05, 0.05], np.full(20, 0.02))])
    else:
        scene = Scene(meshes=[mesh])
    ref = rasterize_reference(scene, d, v, np.zeros(3), step=step, hsr="sum")
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        g = r.render(scene, np.zeros(3), step, "sum")
        assert r.last_margin_px == (MARGIN_MITER_PX if content == "mixed" else MARGIN_TIGHT_PX)
    assert (ref.coverage > 0).sum() > (800 if content == "mixed" else 150)
    lost = (ref.coverage > 1e-3) & (g.coverage < ref.coverage - 0.05)
    assert lost.sum() == 0, int(lost.sum())
    assert np.abs(g.coverage - ref.coverage).max() <= 1e-3
