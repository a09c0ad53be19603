"""The float64 reference rasterizer against ray casting; watertightness, fragment data, hard cases."""

import numpy as np
import pytest
from scipy.ndimage import maximum_filter, minimum_filter

import raster_helpers as rh
from tolerances import EDGE_COVERAGE_MEAN, WATERTIGHT_COVERAGE
from toolkit.errors import InputError
from toolkit.raster import Lines, Mesh, Particles, Scene, rasterize_reference
from toolkit.raster.steps import delta_texture

EYE = np.zeros(3)
TRI_V = np.array([[3.0, -2.0, -1.7], [3.0, 2.2, -0.3], [2.5, 0.1, 2.0], [3.2, 0.0, -3.0]])
TRI_F = np.array([[0, 1, 2], [0, 3, 1]])


def _edge_stats(cov, ref):
    edge = (ref > 0) & (ref < 1)
    pure = minimum_filter(ref, 3) == maximum_filter(ref, 3)
    return float(np.abs(cov - ref)[edge].mean()), float(np.abs(cov - ref)[pure].max()), int(edge.sum())


@pytest.fixture(scope="module")
def edge_case():
    mm = rh.MapMaker(rh.fisheye_dirs, (128, 96), fov_deg=180.0)
    d, v = mm.map()
    ref = rh.supersampled_coverage(mm, TRI_V, TRI_F[:1], EYE, n=16)
    return d, v, ref


@pytest.mark.parametrize("step,ramp,kind,limit", [
    ("pstep", "grad", None, EDGE_COVERAGE_MEAN),
    ("gpstep", "grad", "eq3a", EDGE_COVERAGE_MEAN),
    ("gpstep", "grad", "grad", EDGE_COVERAGE_MEAN),
    ("pstep", "fwidth", None, 0.1),
])
def test_edge_coverage_vs_supersampled_raycast(edge_case, step, ramp, kind, limit, capsys):
    d, v, ref = edge_case
    dl = delta_texture(d, v, kind=kind) if kind else None
    res = rasterize_reference(Scene(meshes=[Mesh(TRI_V, TRI_F[:1])]), d, v, EYE, step=step, ramp=ramp, delta=dl,
                              hsr="sum")
    mean_err, pure_err, n_edge = _edge_stats(res.coverage, ref)
    with capsys.disabled():
        print(f"\n[raster] edge coverage error {step}/{ramp}/{kind}: mean {mean_err:.4f} over {n_edge} edge px")
    assert n_edge > 100
    assert mean_err <= limit
    assert pure_err == 0.0  # interior and empty pixels exact


def test_gpstep_default_delta_on_a_rectilinear_map():
    """Eq. (3a) as printed depends on the pixel frame's orientation; the default (gradient) delta does not."""
    mm = rh.MapMaker(rh.rectilinear_dirs, (128, 96), fov_deg=90.0)
    d, v = mm.map()
    ref = rh.supersampled_coverage(mm, TRI_V, TRI_F[:1], EYE, n=16)
    sc = Scene(meshes=[Mesh(TRI_V, TRI_F[:1])])
    e_default = _edge_stats(rasterize_reference(sc, d, v, EYE, step="gpstep", hsr="sum").coverage, ref)[0]
    e_eq3a = _edge_stats(rasterize_reference(sc, d, v, EYE, step="gpstep", hsr="sum",
                                             delta=delta_texture(d, v, kind="eq3a")).coverage, ref)[0]
    assert e_default <= EDGE_COVERAGE_MEAN < e_eq3a


def test_fwidth_ramp_is_worse_than_gradient(edge_case):
    d, v, ref = edge_case
    sc = Scene(meshes=[Mesh(TRI_V, TRI_F[:1])])
    e_grad = _edge_stats(rasterize_reference(sc, d, v, EYE, ramp="grad", hsr="sum").coverage, ref)[0]
    e_fw = _edge_stats(rasterize_reference(sc, d, v, EYE, ramp="fwidth", hsr="sum").coverage, ref)[0]
    assert e_fw > 2.0 * e_grad


def test_bstep_is_aliased(edge_case):
    d, v, ref = edge_case
    res = rasterize_reference(Scene(meshes=[Mesh(TRI_V, TRI_F[:1])]), d, v, EYE, step="bstep", hsr="sum")
    assert set(np.unique(res.coverage)) <= {0.0, 1.0}
    assert abs(res.coverage.sum() - ref.sum()) < 0.05 * ref.sum()


@pytest.mark.parametrize("maker", ["ico", "random"])
def test_watertight_closed_mesh_around_the_eye(maker, rng):
    mm = rh.MapMaker(rh.fisheye_dirs, (40, 30), fov_deg=180.0)
    d, v = mm.map()
    V, F = rh.icosphere(5) if maker == "ico" else rh.random_sphere(3000, rng)
    if maker == "ico":
        assert len(F) == 20480
    sc = Scene(meshes=[Mesh(V, F)])
    # bstep, summed: every valid pixel exactly once (exactly negated edges + tie break)
    b = rasterize_reference(sc, d, v, EYE, step="bstep", hsr="sum")
    np.testing.assert_array_equal(b.coverage[v], 1.0)
    assert np.all(b.coverage[~v] == 0)
    # pstep, front-to-back accumulation: total coverage 1 everywhere
    for hsr in ("front-to-back", "depth"):
        for miter in (False, True):
            f = rasterize_reference(sc, d, v, EYE, step="pstep", hsr=hsr, miter=miter)
            assert np.abs(f.coverage[v] - 1.0).max() <= WATERTIGHT_COVERAGE, (hsr, miter)
    # pstep, summed: 1 wherever only edges (no vertex) are within reach: pstep(g) + pstep(-g) = 1
    # (on the icosphere: a random hull has sub-pixel slivers, where min() of two ramps is not 1)
    if maker != "ico":
        return
    V, F = rh.icosphere(2)
    s = rasterize_reference(Scene(meshes=[Mesh(V, F)]), d, v, EYE, step="pstep", hsr="sum", miter=False)
    vd = (V - EYE) / np.linalg.norm(V - EYE, axis=1, keepdims=True)
    px = np.pi / 40
    near_vertex = (d.reshape(-1, 3) @ vd.T).max(axis=1).reshape(v.shape) > np.cos(1.5 * px)
    far = v & ~near_vertex
    assert far.sum() > 0.3 * v.sum()
    assert np.abs(s.coverage[far] - 1.0).max() <= WATERTIGHT_COVERAGE


def test_barycentrics_and_depth_match_ray_casting():
    mm = rh.MapMaker(rh.rectilinear_dirs, (48, 36), fov_deg=90.0)
    d, v = mm.map()
    res = rasterize_reference(Scene(meshes=[Mesh(TRI_V, TRI_F)]), d, v, EYE, step="pstep", hsr="depth")
    hit, t = rh.raycast(TRI_V, TRI_F, EYE, d)
    inner = hit & (minimum_filter(hit.astype(int), 3) == 1)
    assert inner.sum() > 100
    b = res.bary[inner]
    np.testing.assert_allclose(b.sum(axis=1), 1.0, atol=1e-12)
    pos = res.prims.pos[res.prim_id[inner]]  # eye-relative A, B, C
    p_bary = np.einsum("ij,ijk->ik", b, pos)
    p_ray = res.depth[inner, None] * d[inner]
    rel = np.linalg.norm(p_bary - p_ray, axis=1) / np.linalg.norm(p_ray, axis=1)
    assert rel.max() <= 1e-5
    np.testing.assert_allclose(res.depth[inner], t[inner], rtol=1e-5)  # open3d is float32


def test_depth_test_keeps_the_nearer_surface():
    mm = rh.MapMaker(rh.rectilinear_dirs, (32, 24), fov_deg=60.0)
    d, v = mm.map()
    big = np.array([[5.0, -20, -20], [5.0, 20, -20], [5.0, 0, 20]])
    near = np.array([[2.0, -0.5, -0.5], [2.0, 0.5, -0.5], [2.0, 0.0, 0.5]])
    sc = Scene(meshes=[Mesh(big, [[0, 1, 2]], colors=np.tile([1.0, 0, 0], (3, 1))),
                       Mesh(near, [[0, 1, 2]], colors=np.tile([0, 1.0, 0], (3, 1)))])
    for hsr in ("depth", "front-to-back"):
        r = rasterize_reference(sc, d, v, EYE, hsr=hsr)
        c = r.color[12, 16]
        assert c[1] == pytest.approx(1.0) and c[0] == pytest.approx(0.0), hsr  # default material is white
        assert r.depth[12, 16] == pytest.approx(2.0 / d[12, 16, 0], rel=1e-9)
        assert np.abs(r.coverage - 1.0).max() <= WATERTIGHT_COVERAGE  # big triangle fills the view


def test_no_antipodal_ghost_for_negative_determinant():
    mm = rh.MapMaker(rh.equirect_dirs, (64, 32))
    d, v = mm.map()
    V = np.array([[3.0, -0.5, -0.5], [3.0, 0.5, -0.5], [3.0, 0.0, 0.5]])
    for F in ([[0, 1, 2]], [[0, 2, 1]]):
        r = rasterize_reference(Scene(meshes=[Mesh(V, F)]), d, v, EYE, hsr="sum")
        front = d[..., 0] > 0
        assert r.coverage[~front].max() == 0.0  # nothing in the back half (the ghost would be at -X)
        assert r.coverage[front].sum() > 1.0


def test_cull_back_drops_the_other_winding():
    mm = rh.MapMaker(rh.rectilinear_dirs, (16, 12), fov_deg=60.0)
    d, v = mm.map()
    V = np.array([[3.0, -0.5, -0.5], [3.0, 0.5, -0.5], [3.0, 0.0, 0.5]])
    a = rasterize_reference(Scene(meshes=[Mesh(V, [[0, 1, 2]])]), d, v, EYE, cull_back=True).coverage.sum()
    b = rasterize_reference(Scene(meshes=[Mesh(V, [[0, 2, 1]])]), d, v, EYE, cull_back=True).coverage.sum()
    # [0, 1, 2]: outward normal (V1 - V0) x (V2 - V0) = +X, away from the eye -> a back face, culled;
    # [0, 2, 1] faces the eye and stays
    assert a == 0 and b > 1.0


def test_cull_back_keeps_the_outside_of_a_closed_mesh():
    """An outward-wound closed mesh seen from outside: culling must keep the near side (same depth
    as without culling), not the far side."""
    import trimesh

    mm = rh.MapMaker(rh.rectilinear_dirs, (24, 24), fov_deg=40.0)
    d, v = mm.map()
    ico = trimesh.creation.icosphere(subdivisions=2, radius=0.5)
    V = np.asarray(ico.vertices) + np.array([3.0, 0.0, 0.0]) + EYE
    sc = Scene(meshes=[Mesh(V, ico.faces)])
    both = rasterize_reference(sc, d, v, EYE)
    culled = rasterize_reference(sc, d, v, EYE, cull_back=True)
    inside = culled.coverage > 0.999
    assert inside.sum() > 20
    # the near-side hit of the same mesh, ray cast by Open3D (float32)
    import open3d as o3d

    rc = o3d.t.geometry.RaycastingScene()
    rc.add_triangles(o3d.core.Tensor((V - EYE).astype(np.float32)), o3d.core.Tensor(ico.faces.astype(np.uint32)))
    rays = np.concatenate([np.zeros((inside.sum(), 3)), d[inside]], axis=1).astype(np.float32)
    near = rc.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    hit = np.isfinite(near)
    # internal edges are hard: no summed ramps of small triangles near silhouette vertices cover a miss
    assert hit.all()
    np.testing.assert_allclose(culled.depth[inside][hit], near[hit], rtol=1e-5)
    # two-sided rendering resolves to the same near side (no extrapolated edge depth wins)
    np.testing.assert_allclose(both.depth[inside][hit], near[hit], rtol=1e-5)


def test_eye_distance_to_triangle_inside_edge_and_vertex():
    from toolkit.raster.primitives import eye_distance_to_triangle

    A = np.array([[-1.0, -1.0, 2.0], [1.0, 1.0, 2.0], [3.0, 0.0, 0.0]])
    B = np.array([[1.0, -1.0, 2.0], [2.0, 1.0, 2.0], [4.0, 0.0, 0.0]])
    C = np.array([[0.0, 1.0, 2.0], [1.0, 2.0, 2.0], [3.0, 1.0, 0.0]])
    d = eye_distance_to_triangle(A, B, C)
    np.testing.assert_allclose(d, [2.0, np.sqrt(6.0), 3.0], rtol=1e-12)


def test_triangles_behind_and_around_the_eye():
    mm = rh.MapMaker(rh.equirect_dirs, (64, 32))
    d, v = mm.map()
    # behind the eye (-X): seen in the 360 map at the back, not in front
    V = np.array([[-3.0, -0.5, -0.5], [-3.0, 0.5, -0.5], [-3.0, 0.0, 0.5]])
    r = rasterize_reference(Scene(meshes=[Mesh(V, [[0, 1, 2]])]), d, v, EYE, hsr="sum")
    assert r.coverage[d[..., 0] > 0].max() == 0 and r.coverage.sum() > 1
    # a huge triangle just below the eye covers almost the lower hemisphere
    V = np.array([[1e3, 0, -0.01], [-5e2, 8.7e2, -0.01], [-5e2, -8.7e2, -0.01]])
    mm16 = rh.MapMaker(rh.equirect_dirs, (64, 32))
    ref = rh.supersampled_coverage(mm16, V, [[0, 1, 2]], EYE, n=8)
    r = rasterize_reference(Scene(meshes=[Mesh(V, [[0, 1, 2]])]), d, v, EYE, hsr="sum")
    assert np.isfinite(r.coverage).all() and np.isfinite(r.depth).all()
    assert np.abs(r.coverage - ref).mean() < 0.01
    assert r.coverage[d[..., 2] > 0.05].max() == 0.0


def test_vertex_very_near_and_at_the_eye():
    mm = rh.MapMaker(rh.equirect_dirs, (64, 32))
    d, v = mm.map()
    for a0 in ([1e-9, 1e-9, -1e-9], [0.0, 0.0, -1e-6]):
        V = np.array([a0, [3.0, 1.0, -1.0], [3.0, -1.0, -1.0]])
        ref = rh.analytic_coverage(mm, V, [[0, 1, 2]], EYE, n=8)  # float32 ray casting fails here
        r = rasterize_reference(Scene(meshes=[Mesh(V, [[0, 1, 2]])]), d, v, EYE, hsr="sum")
        for a in (r.coverage, r.depth, r.color):
            assert np.isfinite(a).all()
        edge = (ref > 0) & (ref < 1)
        assert np.abs(r.coverage - ref).sum() <= 0.1 * ref.sum() + 0.25 * edge.sum() + 1
        assert r.depth.max() <= np.linalg.norm(V, axis=1).max() + 1e-9
    V0 = V.copy()
    V0[0] = 0.0  # a vertex at the eye: zero solid angle, culled
    r0 = rasterize_reference(Scene(meshes=[Mesh(V0, [[0, 1, 2]])]), d, v, EYE, hsr="sum")
    assert r0.coverage.max() == 0.0


def test_edge_on_and_nearly_edge_on():
    mm = rh.MapMaker(rh.rectilinear_dirs, (48, 36), fov_deg=90.0)
    d, v = mm.map()
    # eye exactly in the plane z = 0: culled
    V = np.array([[3.0, -1.0, 0.0], [3.0, 1.0, 0.0], [5.0, 0.0, 0.0]])
    r = rasterize_reference(Scene(meshes=[Mesh(V, [[0, 1, 2]])]), d, v, EYE)
    assert r.coverage.max() == 0.0
    # nearly edge-on (G.N -> 0): a sliver, finite depth within the vertex distances
    V[:, 2] = [0.0, 0.0, 1e-4]
    r = rasterize_reference(Scene(meshes=[Mesh(V, [[0, 1, 2]])]), d, v, EYE)
    assert np.isfinite(r.depth).all() and np.isfinite(r.coverage).all()
    assert r.depth.max() <= np.linalg.norm(V, axis=1).max() + 1e-9
    assert r.coverage.sum() < 48  # at most about a line of pixels
    ref = rh.supersampled_coverage(mm, V, [[0, 1, 2]], EYE, n=16)
    assert abs(r.coverage.sum() - ref.sum()) < 0.5 * 48


def test_sliver_coverage_is_bounded():
    mm = rh.MapMaker(rh.rectilinear_dirs, (64, 48), fov_deg=90.0)
    d, v = mm.map()
    V = np.array([[3.0, -2.5, -0.3], [3.0, 2.5, -0.28], [3.0, 2.5, -0.3]])
    ref = rh.supersampled_coverage(mm, V, [[0, 1, 2]], EYE, n=16)
    r = rasterize_reference(Scene(meshes=[Mesh(V, [[0, 1, 2]])]), d, v, EYE, hsr="sum")
    assert r.coverage.max() <= 1.0
    # a 0.3 px high sliver: min() of the edge steps over-covers (up to ~0.5 px per column), bounded
    cols = (ref > 0).any(axis=0).sum()
    assert ref.sum() < r.coverage.sum() <= ref.sum() + 0.5 * cols


def test_world_far_from_the_origin():
    mm = rh.MapMaker(rh.fisheye_dirs, (48, 32), fov_deg=180.0)
    d, v = mm.map()
    off = np.array([1e6, -2e6, 1e6])
    a = rasterize_reference(Scene(meshes=[Mesh(TRI_V, TRI_F)]), d, v, EYE)
    b = rasterize_reference(Scene(meshes=[Mesh(TRI_V + off, TRI_F)]), d, v, EYE + off)
    assert np.abs(a.coverage - b.coverage).max() < 1e-6
    assert np.abs(a.depth - b.depth).max() < 1e-6


def test_particles_and_eye_inside_a_particle():
    mm = rh.MapMaker(rh.equirect_dirs, (64, 32))
    d, v = mm.map()
    c, rad = np.array([3.0, 0.5, 0.2]), 0.8
    r = rasterize_reference(Scene(particles=[Particles([c], [rad])]), d, v, EYE, hsr="sum")
    # supersampled analytic reference: the directions within the sphere's angular radius
    ds, _ = mm.supersampled(8)
    inside = ds @ (c / np.linalg.norm(c)) >= np.sqrt(1 - rad ** 2 / c.dot(c))
    ref = inside.reshape(32, 8, 64, 8).mean(axis=(1, 3))
    assert np.abs(r.coverage - ref)[(ref > 0) & (ref < 1)].mean() < 0.05
    hit = ref == 1
    gp = d[hit] @ c
    np.testing.assert_allclose(r.depth[hit], gp - np.sqrt(gp ** 2 - c.dot(c) + rad ** 2), rtol=1e-9)
    # eye inside: everything covered, depth = distance to the far surface, finite
    r = rasterize_reference(Scene(particles=[Particles([[0.1, 0.0, 0.0]], [1.0])]), d, v, EYE, hsr="sum")
    np.testing.assert_array_equal(r.coverage, 1.0)
    gp = d @ np.array([0.1, 0, 0])
    np.testing.assert_allclose(r.depth, gp + np.sqrt(gp ** 2 - 0.01 + 1.0), rtol=1e-9)


def test_lines_aliased_and_smooth():
    mm = rh.MapMaker(rh.rectilinear_dirs, (64, 48), fov_deg=90.0)
    d, v = mm.map()
    seg = np.array([[[3.0, -2.0, -0.5], [3.0, 2.0, 0.7]]])
    for step in ("pstep", "bstep", "gpstep"):
        for width in (1.0, 3.0):
            r = rasterize_reference(Scene(lines=[Lines(seg, width_px=width)]), d, v, EYE, step=step, hsr="sum")
            # the line crosses about 40 columns; its integral is about length x width pixels
            cols = (r.coverage > 0).any(axis=0).sum()
            per_col = r.coverage.sum() / max(cols, 1)
            assert 0.75 * width <= per_col <= 1.6 * width + 0.3, (step, width, per_col)
            if step == "bstep":
                assert set(np.unique(r.coverage)) <= {0.0, 1.0}
    r = rasterize_reference(Scene(lines=[Lines(seg)]), d, v, EYE, hsr="depth")
    assert np.isfinite(r.depth).all()
    on = r.coverage > 0.5
    p = r.depth[on, None] * d[on]
    # distance from the line through A, B
    a, b = seg[0]
    dist = np.linalg.norm(np.cross(p - a, b - a), axis=1) / np.linalg.norm(b - a)
    assert dist.max() < 0.05


def test_bad_options():
    d = np.zeros((2, 2, 3))
    d[..., 2] = 1
    v = np.ones((2, 2), bool)
    with pytest.raises(InputError, match="allowed"):
        rasterize_reference(Scene(), d, v, EYE, step="nope")
    with pytest.raises(InputError, match="allowed"):
        rasterize_reference(Scene(), d, v, EYE, hsr="zbuffer")


def test_empty_scene_and_invalid_pixels_are_zero():
    mm = rh.MapMaker(rh.fisheye_dirs, (32, 24), fov_deg=180.0)
    d, v = mm.map()
    r = rasterize_reference(Scene(meshes=[Mesh(TRI_V, TRI_F)]), d, v, EYE)
    assert (~v).any()
    assert r.coverage[~v].max() == 0 and r.depth[~v].max() == 0
    r = rasterize_reference(Scene(), d, v, EYE)
    assert r.coverage.max() == 0 and (r.prim_id == -1).all()
