"""Edge adjacency of the per-triangle setup: anti-aliasing only on boundary edges.

Closed meshes: internal edges (two kept triangles of one mesh seen side by side) are tested hard and
watertight under pstep/gpstep, so that the summed masks of small triangles meeting near a silhouette
do not over-cover; silhouettes keep the ramp. Checked against the bench's ray-cast ground truth.
"""

import dataclasses

import numpy as np
import pytest

import raster_helpers as rh
from toolkit.raster import Mesh, Scene, rasterize_reference
from toolkit.raster.primitives import SOFT_ALL, build_primitives, internal_edges

EYE = np.zeros(3)
# float32 vs float64 coverage (pstep/gpstep ramps)
COV_F32 = 1e-3


def test_internal_edges_of_two_triangles():
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    # side by side: edge 1-2 runs 1->2 in the first face and 2->1 in the second
    side = internal_edges(np.array([[0, 1, 2], [2, 1, 3]]), V)
    np.testing.assert_array_equal(side, [[False, True, False], [True, False, False]])
    # a fold (both run 1->2): only the second (the farther in front-to-back order) is hard
    fold, far = internal_edges(np.array([[0, 1, 2], [3, 1, 2]]), V, return_folds=True)
    np.testing.assert_array_equal(fold, [[False, False, False], [False, True, False]])
    np.testing.assert_array_equal(far, fold)
    assert not internal_edges(np.array([[0, 1, 2], [2, 1, 3]]), V, return_folds=True)[1].any()
    # duplicated (unwelded) vertices with the same coordinates are matched
    V2 = np.concatenate([V, V[1:3]])
    np.testing.assert_array_equal(internal_edges(np.array([[0, 1, 2], [5, 4, 3]]), V2), side)
    # an edge of three faces (non-manifold) is a boundary
    V3 = np.concatenate([V, [[0.5, 0.5, 1.0]]])
    three = internal_edges(np.array([[0, 1, 2], [2, 1, 3], [2, 1, 4]]), V3)
    assert not three.any()
    assert internal_edges(np.zeros((0, 3), np.int64), V).shape == (0, 3)


def test_soft_bits_of_a_closed_mesh():
    V, F = rh.icosphere(2)
    around = build_primitives(Scene(meshes=[Mesh(V, F)]), EYE)  # the eye inside: no silhouette
    assert len(around) == len(F) and np.all(around.soft == 0)
    c = np.array([6.0, 0.0, 0.0])
    out = build_primitives(Scene(meshes=[Mesh((V - V.mean(0)) / 5.0 + c, F)]), EYE, cull_back=True)
    # seen from outside (radius 1 at 6 m): 5/12 of the sphere kept, the silhouette ring soft, the rest hard
    assert 0.35 * len(F) < len(out) < 0.5 * len(F)
    n_soft = np.unpackbits(out.soft.astype(np.uint8)[:, None], axis=1).sum()
    assert 0 < n_soft < 0.2 * 3 * len(out) and out.soft.max() <= SOFT_ALL  # culled: no folds
    # without culling the silhouette is a fold: the near face ramps it, the far face's ramp moves in
    both = build_primitives(Scene(meshes=[Mesh((V - V.mean(0)) / 5.0 + c, F)]), EYE, cull_back=False)
    n_far = np.unpackbits((both.soft >> 3).astype(np.uint8)[:, None], axis=1).sum()
    n_near = np.unpackbits((both.soft & SOFT_ALL).astype(np.uint8)[:, None], axis=1).sum()
    assert n_far > 10 and n_near == n_far  # a closed mesh: every soft edge is a fold
    # the soft triangles are the outermost ring as seen from the eye
    cen = out.pos.mean(axis=1)
    ang = np.arccos(cen @ (c / 6.0) / np.linalg.norm(cen, axis=1))
    assert ang[out.soft != 0].min() >= np.percentile(ang[out.soft == 0], 75), (ang[out.soft != 0].min(), ang.max())
    tri = build_primitives(Scene(meshes=[Mesh(V[:3] + c, [[0, 1, 2]])]), EYE)
    assert tri.soft.tolist() == [SOFT_ALL]


@pytest.mark.parametrize("step", ["pstep", "gpstep"])
def test_closed_mesh_around_the_eye_is_covered_exactly_once(step):
    d, v = rh.MapMaker(rh.fisheye_dirs, (40, 30), fov_deg=180.0).map()
    V, F = rh.icosphere(3)
    sc = Scene(meshes=[Mesh(V, F)])
    for miter in (True, False):
        s = rasterize_reference(sc, d, v, EYE, step=step, hsr="sum", miter=miter)
        np.testing.assert_array_equal(s.coverage[v], 1.0)  # every internal edge hard and watertight
        assert np.all(s.coverage[~v] == 0)


@pytest.fixture(scope="module")
def bench_case():
    from toolkit.bench import cases_raster as cr
    from toolkit.bench.baselines import raycast_render
    from toolkit.bench.scenes import bench_scene

    wl = cr.fisheye_workload((160, 90))
    sc = bench_scene(1000)
    d, ok = wl.sample_dirs(8)
    gt = raycast_render(sc.vertices, sc.faces, sc.colors, d, ok, wl.eye)
    return cr, wl, cr.raster_scene(sc), gt


# measured on the bench scene (160x90 fisheye, 1000 triangles of closed meshes): edge error with
# culling bstep 0.228, pstep 0.036, gpstep 0.039 (before: 0.089, 0.092); without culling pstep 0.046,
# gpstep 0.049 (before: 0.280, 0.278)
@pytest.mark.parametrize("hsr", ["depth", "front-to-back"])
def test_closed_mesh_silhouettes_beat_bstep(bench_case, hsr):
    cr, wl, scene, gt = bench_case
    err = {}
    for cull in (True, False):
        for step in ("bstep", "pstep", "gpstep"):
            f = rasterize_reference(scene, wl.dirs, wl.valid, wl.eye, step=step, hsr=hsr, cull_back=cull)
            err[cull, step] = cr.accuracy(cr.frame_of(f), gt, wl.valid)["edge cov err mean"]
    for step in ("pstep", "gpstep"):
        assert err[True, step] < 0.06 and err[True, step] < 0.3 * err[True, "bstep"], err
        assert err[False, step] < 0.07 and err[False, step] < 0.3 * err[False, "bstep"], err


@pytest.mark.gl
def test_gl_matches_the_reference_with_edge_flags(gl_ctx, bench_case):
    from toolkit.raster.gl_raster import Rasterizer, pack_primitives

    cr, wl, scene, gt = bench_case
    prims = build_primitives(scene, wl.eye, cull_back=True)
    assert np.any(prims.soft == 0) and np.any(prims.soft != 0)
    np.testing.assert_array_equal(pack_primitives(prims)[:, 5, 0].astype(np.int64) & 63, prims.soft)
    n = wl.valid.sum()
    with Rasterizer(gl_ctx, wl.dirs, wl.valid, tile=16) as r:
        for cull, step, hsr in ((True, "pstep", "depth"), (True, "gpstep", "front-to-back"), (False, "pstep", "sum"),
                                (False, "gpstep", "depth")):
            g = r.render(scene, wl.eye, step, hsr, cull_back=cull)
            ref = rasterize_reference(scene, wl.dirs, wl.valid, wl.eye, step=step, hsr=hsr, cull_back=cull)
            dc = np.abs(g.coverage - ref.coverage)
            # a pixel centre exactly on a hard internal edge may flip to the neighbour in float32
            assert np.percentile(dc, 99.9) <= COV_F32 and (dc > 0.05).sum() <= 0.002 * n, (cull, step, hsr)
            eg = cr.accuracy(cr.frame_of(g), gt, wl.valid)["edge cov err mean"]
            er = cr.accuracy(cr.frame_of(ref), gt, wl.valid)["edge cov err mean"]
            assert abs(eg - er) <= 2e-3, (cull, step, hsr, eg, er)


@pytest.mark.gl
@pytest.mark.parametrize("miter", [True, False])
def test_gl_closed_mesh_around_the_eye_is_covered_exactly_once(gl_ctx, miter):
    from toolkit.raster.gl_raster import Rasterizer

    d, v = rh.MapMaker(rh.fisheye_dirs, (64, 48), fov_deg=180.0).map()
    V, F = rh.icosphere(4)
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        for step in ("pstep", "gpstep"):
            s = r.render(Scene(meshes=[Mesh(V, F)]), EYE, step, "sum", miter=miter)
            np.testing.assert_array_equal(s.coverage[v], 1.0)
            assert np.all(s.coverage[~v] == 0)


@pytest.mark.parametrize("cull", [True, False])
def test_cached_edge_topology_gives_the_per_frame_edge_flags(cull, rng):
    """edge_topology (once per mesh) + edge_flags (per frame) == internal_edges on the kept faces, for
    closed meshes, meshes with borders and meshes with inconsistently wound faces."""
    from toolkit.raster.primitives import edge_flags, edge_topology, setup_triangles

    V, F = rh.icosphere(2)
    F = F.copy()
    cases = {"closed": F, "border": F[rng.permutation(len(F))[: len(F) * 2 // 3]]}
    wob = F.copy()
    flip = rng.random(len(F)) < 0.2
    wob[flip] = wob[flip][:, [0, 2, 1]]
    cases["rewound"] = wob
    n_inner = n_fold = 0
    for name, faces in cases.items():
        for eye in (np.zeros(3), np.array([0.3, -0.2, 9.0])):  # inside and outside the sphere
            rel = V - eye
            fields, keep, flipped = setup_triangles(rel[faces[:, 0]], rel[faces[:, 1]], rel[faces[:, 2]], cull_back=cull)
            k = np.flatnonzero(keep)[np.argsort(fields["key"], kind="stable")]
            fk = np.where(flipped[k][:, None], faces[k][:, [0, 2, 1]], faces[k])
            want_in, want_far = internal_edges(fk, V, return_folds=True)
            mate, same = edge_topology(faces, V)
            got_in, got_far = edge_flags(mate, same, k, flipped[k], len(faces))
            np.testing.assert_array_equal(got_in, want_in, err_msg=f"{name} eye={eye}")
            np.testing.assert_array_equal(got_far, want_far, err_msg=f"{name} eye={eye}")
            n_inner += int(want_in.sum())
            n_fold += int(want_far.sum())
    assert n_inner > 0 and (cull or n_fold > 0)  # the cases exercise pairs (and folds without culling)
    # the topology is cached by content: the same arrays again, no recomputation
    assert edge_topology(F, V)[0] is edge_topology(F.copy(), V.copy())[0]


def test_by_kind_order_is_the_lexsort_of_kind_and_key(rng):
    """build_primitives(by_kind=True) sorts each kind's parts on their own (the line and particle parts
    arrive sorted): the same records, in the same order, as the stable lexsort of (kind, key) of all."""
    from toolkit.raster import Lines, Material, Mesh, Particles, Scene
    from toolkit.raster.dispatch import pack_primitives
    from toolkit.raster.primitives import build_primitives

    def mesh(c):
        V = rng.normal(size=(30, 3)) * 0.3 + c
        return Mesh(V, rng.integers(0, 30, size=(20, 3)))

    segs = rng.normal(size=(40, 2, 3)) + np.array([0.0, 0.0, 3.0])
    segs[5] = segs[3]  # equal keys: the stable order decides
    cen = rng.normal(size=(50, 3)) * 2 + np.array([0.0, 3.0, 0.0])
    cen[7] = cen[2]
    sc = Scene(meshes=[mesh((2.0, 0, 0)), mesh((0, 0, 2.0))],
               lines=[Lines(segs[:25]), Lines(segs[25:], width_px=2.0)],
               particles=[Particles(cen, rng.uniform(0.05, 0.2, 50))],
               materials=[Material(shading="flat")])
    eye = np.array([0.1, -0.2, 0.3])
    got = build_primitives(sc, eye, by_kind=True)
    ref = build_primitives(sc, eye, by_kind=False)
    ref = ref.take(np.lexsort((ref.key, ref.kind)))
    assert len(got) == len(ref) > 100
    assert hasattr(got, "parts")  # several kinds: joined lazily (JoinedPrimitives), field by field here
    for f in dataclasses.fields(ref):
        np.testing.assert_array_equal(getattr(got, f.name), getattr(ref, f.name), err_msg=f.name)
    np.testing.assert_array_equal(pack_primitives(got), pack_primitives(got.joined()))


def test_empty_fields_follow_the_record_layout():
    """_empty makes every field of Primitives, eager (writable zeros, soft all ramped) or lazy (read-only
    views of the same values)."""
    from toolkit.raster.primitives import FIELD_SHAPES, FIELDS, INT_FIELDS, SOFT_ALL, _empty

    assert tuple(FIELD_SHAPES) == FIELDS
    for lazy in (False, True):
        row = _empty(5, lazy=lazy)
        for k, shape in FIELD_SHAPES.items():
            a = row[k]
            assert a.shape == (5,) + shape and a.dtype == (np.int64 if k in INT_FIELDS else np.float64), k
            assert np.all(a == (SOFT_ALL if k == "soft" else 0)), k
            assert a.flags.writeable != lazy, k


@pytest.mark.gl
def test_degenerate_lines_and_particles_are_not_drawn_in_any_order(gl_ctx):
    """Zero radii, zero-length segments and segments through the eye: the setup drops them (sorted or in
    the scene's order; a particle around the eye stays), a frame of nothing but them is empty, and beside
    real ones the depth mode's frame (scene order) is the reference's (sorted) and finite."""
    from toolkit.projection import parse_model, perspective_map
    from toolkit.raster import Lines, Material, Particles
    from toolkit.raster.gl_raster import Rasterizer

    eye = np.array([0.0, 0.0, 1.2])
    bad_p = Particles(np.array([[3.0, 0.0, 1.2], eye, [2.0, 1.0, 1.5]]), np.array([0.0, 0.3, 0.0]))
    bad_l = Lines(np.array([[[2.0, 0.0, 1.0], [2.0, 0.0, 1.0]], [eye, [3.0, 0.0, 1.2]],
                            [eye - [1.0, 0.0, 0.0], eye + [1.0, 0.0, 0.0]]]))
    good_p = Particles(np.array([[3.0, 0.5, 1.4], [4.0, -0.5, 1.0]]), np.array([0.2, 0.3]))
    good_l = Lines(np.array([[[3.0, -1.0, 1.0], [3.0, 1.0, 1.4]]]), width_px=2.0)
    mat = [Material(shading="unlit")]
    for sort in (True, False):
        prims = build_primitives(Scene(lines=[bad_l], particles=[bad_p], materials=mat), eye, by_kind=True,
                                 sort_sprites=sort)
        assert len(prims) == 1 and prims.kind[0] == 2  # only the particle around the eye (radius 0.3) stays
    d, v = perspective_map(parse_model("fisheye:fov=180"), (64, 48))
    d = d @ rh.WORLD_FROM_CAM_X.T
    zero_r = Particles(bad_p.centers[[0, 2]], bad_p.radii[[0, 2]])
    only_bad = Scene(lines=[bad_l], particles=[zero_r], materials=mat)
    mixed = Scene(lines=[bad_l, good_l], particles=[zero_r, good_p], materials=mat)
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        empty = r.render(only_bad, eye, "gpstep", "depth")
        assert empty.coverage.max() == 0 and (empty.prim_id == -1).all()
        g = r.render(mixed, eye, "gpstep", "depth")
        same = rh.same_winner(r, g, ref := rasterize_reference(mixed, d, v, eye, step="gpstep", hsr="depth"))
    assert np.isfinite(g.color).all() and np.isfinite(g.coverage).all() and np.isfinite(g.depth).all()
    assert (g.coverage > 0.5).sum() > 20  # the real line and particles are drawn
    assert np.abs(g.coverage - ref.coverage).max() <= 1e-3 and same.mean() >= 0.999
