"""cull_back="auto" (the default): the back faces of the closed parts that the eye cannot see
(toolkit.raster.topology.auto_cull), against independent computations and the two-sided picture."""

import numpy as np
import pytest
import raster_helpers as rh

from toolkit.errors import InputError
from toolkit.raster import Mesh, Rasterizer, Scene, rasterize_reference
from toolkit.raster.primitives import build_primitives
from toolkit.raster.topology import auto_cull, check_cull, closed_parts, winding_numbers


def _ico(sub, r, c):
    return rh.icosphere(sub, radius=r, center=c)  # trimesh: outward normals in the stored winding


def _join(*parts):
    V, F, off = [], [], 0
    for v, f in parts:
        V.append(np.asarray(v, float))
        F.append(np.asarray(f) + off)
        off += len(v)
    return np.concatenate(V), np.concatenate(F)


def test_winding_numbers_against_half_spaces(rng):
    """A convex mesh holds a point iff the point is behind every face plane: winding 1 there, else 0;
    -1 inside with the winding reversed."""
    c = np.array([0.3, -0.2, 0.1])
    V, F = _ico(2, 1.0, c)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    P = c + rng.uniform(-1.4, 1.4, (200, 3))
    side = np.einsum("fk,pfk->pf", n / np.linalg.norm(n, axis=1, keepdims=True), P[:, None] - V[F[:, 0]][None])
    P = P[np.abs(side).min(axis=1) > 1e-3]  # not on a face plane
    inside = np.all(np.einsum("fk,pfk->pf", n, P[:, None] - V[F[:, 0]][None]) < 0, axis=1)
    assert 10 < inside.sum() < len(P) - 10
    label = np.zeros(len(F), np.int64)
    w = np.array([winding_numbers(F, V, p, label, 1)[0] for p in P])
    np.testing.assert_allclose(w, inside.astype(float), atol=1e-9)
    w_rev = np.array([winding_numbers(F[:, ::-1], V, p, label, 1)[0] for p in P])
    np.testing.assert_allclose(w_rev, -inside.astype(float), atol=1e-9)


def test_closed_parts_of_one_mesh():
    a = _ico(1, 1.0, (0.0, 0.0, 0.0))
    b = _ico(1, 0.5, (3.0, 0.0, 0.0))
    sheet = ([[0, 5, 0], [1, 5, 0], [0, 6, 0]], [[0, 1, 2]])  # open
    double = ([[0, -5, 0], [1, -5, 0], [0, -6, 0]], [[0, 1, 2], [0, 2, 1]])  # closed, no volume
    V, F = _join(a, (b[0], b[1][:, ::-1]), sheet, double)
    p = closed_parts(F, V)
    assert p.n == 4
    na, nb = len(a[1]), len(b[1])
    parts = [p.label[0], p.label[na], p.label[na + nb], p.label[-1]]
    assert len(set(parts)) == 4
    assert np.all(p.label[:na] == parts[0]) and np.all(p.label[na:na + nb] == parts[1])
    assert p.usable[parts].tolist() == [True, True, False, False]
    assert p.outward[parts[0]] and not p.outward[parts[1]]
    np.testing.assert_allclose(p.lo[parts[1]], b[0].min(axis=0))
    np.testing.assert_allclose(p.hi[parts[1]], b[0].max(axis=0))
    assert closed_parts(F, V) is p  # cached with the topology


def test_auto_cull_decisions():
    V, F = _ico(1, 1.0, (0.0, 0.0, 0.0))
    assert auto_cull(F, V, (5.0, 0.0, 0.0)) is True  # an object seen from outside
    assert auto_cull(F, V, (0.95, 0.95, 0.0)) is True  # inside its box, outside it: the winding number
    assert auto_cull(F, V, (0.0, 0.1, 0.0)) is False  # inside an object: its back faces are what it sees
    room = F[:, ::-1]  # normals in: a room
    assert auto_cull(room, V, (0.0, 0.1, 0.0)) is True
    assert auto_cull(room, V, (5.0, 0.0, 0.0)) is False
    assert auto_cull(F[:-1], V, (5.0, 0.0, 0.0)) is False  # open: its inside shows through the hole
    on_face = V[F[0]].mean(axis=0)  # the eye on the surface: winding 1/2, nothing culled
    assert auto_cull(F, V, on_face) is False
    V2, F2 = _join((V, F), _ico(1, 0.5, (3.0, 0.0, 0.0)))
    m = auto_cull(F2, V2, (0.0, 0.1, 0.0))  # inside the first, outside the second
    assert isinstance(m, np.ndarray) and m.tolist() == [False] * len(F) + [True] * (len(F2) - len(F))
    with pytest.raises(InputError, match="cull_back 'front'"):
        check_cull("front")
    assert auto_cull(np.zeros((0, 3), np.int64), V, (5.0, 0.0, 0.0)) is False  # no faces
    V_nan = V.copy()
    V_nan[0] = np.nan  # a non-finite vertex: its part has no usable volume, nothing is culled
    assert auto_cull(F, V_nan, (5.0, 0.0, 0.0)) is False
    for ok in (True, False, "auto", np.True_):
        check_cull(ok)
    with pytest.raises(InputError, match="cull_back 1 "):
        check_cull(1)


def _field():
    """Closed spheres around the eye and one open bowl (two-sided), in one mesh and in two."""
    parts = [_ico(2, 0.5, (2.0 * np.cos(a), 2.0 * np.sin(a), 0.3 * np.sin(3 * a)))
             for a in np.linspace(-1.2, 1.2, 5)]
    bv, bf = _ico(2, 0.5, (2.5, 0.0, 0.9))
    keep = bv[bf].mean(axis=1)[:, 2] < 0.95  # the top cut off: open
    return _join(*parts), (bv, bf[keep])


def test_auto_culls_the_hidden_faces_only_and_is_more_accurate():
    """Against the two-sided frame (float64 reference): fewer primitives (the closed parts' back faces,
    none of the open bowl's), the same pixels wherever a front face covers the whole pixel, and on
    the silhouettes closer to a 16x16 ray cast (here 0.107 against 0.125 mean error: the ramps of the
    back faces behind a silhouette pixel added coverage that the front faces already had; on finer
    meshes the two can tie, the benchmark's closed class measures it at 1280x720)."""
    (V, F), (bv, bf) = _field()
    eye = np.zeros(3)
    mm = rh.MapMaker(rh.fisheye_dirs, (48, 36), fov_deg=180.0)
    d, v = mm.map()
    sc = Scene(meshes=[Mesh(V, F), Mesh(bv, bf)])
    n_auto, n_two, n_back = (len(build_primitives(sc, eye, cull_back=c)) for c in ("auto", False, True))
    n_bowl_back = len(build_primitives(Scene(meshes=[Mesh(bv, bf)]), eye, cull_back=False)) - len(
        build_primitives(Scene(meshes=[Mesh(bv, bf)]), eye, cull_back=True))
    assert n_bowl_back > 0 and n_auto == n_back + n_bowl_back < n_two
    truth = rh.supersampled_coverage(mm, *_join((V, F), (bv, bf)), eye, n=16)
    err = {}
    for cull in ("auto", False):
        r = rasterize_reference(sc, d, v, eye, step="gpstep", cull_back=cull)
        err[cull] = r
    a, b = err["auto"], err[False]
    full = (a.coverage >= 1.0) & (b.coverage >= 1.0)
    assert full.sum() > 100
    np.testing.assert_array_equal(a.color[full], b.color[full])
    np.testing.assert_array_equal(a.depth[full], b.depth[full])
    edge = v & (truth > 0) & (truth < 1)
    e_auto = np.abs(a.coverage - truth)[edge].mean()
    e_two = np.abs(b.coverage - truth)[edge].mean()
    assert edge.sum() > 100 and e_auto < e_two - 0.005, (e_auto, e_two)


@pytest.mark.gl
def test_gl_auto_cull_follows_the_eye_like_the_reference(gl_ctx):
    """The GPU triangle setup's per-face cull bits (one mesh, the eye inside one of its parts, then
    outside all of them, then back): each frame as the float64 reference's, and as the GPU's own
    two-sided frame wherever a pixel is wholly covered."""
    (V, F), _ = _field()
    c0 = V[: len(V) // 5].mean(axis=0)  # the first sphere's centre
    sc = Scene(meshes=[Mesh(V, F)])
    d, v = rh.MapMaker(rh.fisheye_dirs, (64, 48), fov_deg=180.0).map()
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        for eye in (c0, np.zeros(3), c0 + [0.05, 0.0, 0.0], np.zeros(3)):
            mask = auto_cull(F, V, eye)
            g = r.render(sc, eye, "gpstep", "depth")
            ref = rasterize_reference(sc, d, v, eye, step="gpstep")
            assert g.primitives == len(build_primitives(sc, eye)) < len(build_primitives(sc, eye, cull_back=False))
            dc = np.abs(g.coverage - ref.coverage)
            assert np.percentile(dc, 99.5) <= 2e-3 and (dc > 0.05).sum() <= 0.003 * v.sum()
            assert (np.abs(g.color - ref.color).max(axis=-1) > 1e-3).sum() <= 0.005 * v.sum()
            two = r.render(sc, eye, "gpstep", "depth", cull_back=False)
            full = (g.coverage > 1 - 1e-6) & (two.coverage > 1 - 1e-6)
            assert full.sum() > 100
            np.testing.assert_allclose(g.depth[full], two.depth[full], rtol=1e-5)
            if eye is c0 or eye[0] != 0.0:
                assert isinstance(mask, np.ndarray) and not mask.all() and mask.any()
            else:
                assert mask is True


def test_auto_culls_nothing_in_the_sum_mode():
    """The sum mode adds every surface, hidden ones too: "auto" (which rests on occlusion) draws it
    two-sided there, so a closed sphere seen from outside sums both of its sides."""
    V, F = _ico(2, 0.6, (2.0, 0.0, 0.0))
    sc = Scene(meshes=[Mesh(V, F)])
    d, v = rh.MapMaker(rh.fisheye_dirs, (32, 24), fov_deg=180.0).map()
    eye = np.zeros(3)
    auto, two, back = (rasterize_reference(sc, d, v, eye, step="bstep", hsr="sum", cull_back=c)
                       for c in ("auto", False, True))
    np.testing.assert_array_equal(auto.coverage, two.coverage)
    inside = back.coverage >= 1.0
    assert inside.sum() > 20 and np.all(two.coverage[inside] >= 2.0 - 1e-9)  # front and back both summed


def test_a_room_sums_its_solid_angles_once_while_the_eye_moves_inside(monkeypatch):
    """The eye inside a room mesh (normals in; its box holds the eye): the winding number is summed again
    only when the eye leaves the ball its last sum holds in (no face nearer), not every frame; the
    decisions stay those of a fresh sum, also after the eye walks out through a wall and back."""
    from toolkit.raster import topology

    V, F = _ico(3, 3.0, (0.0, 0.0, 1.5))
    room = F[:, ::-1]
    wall = np.array([2.97, 0.5, 2.0])  # just outside the curved wall, inside its box
    inside = bool(topology.winding_numbers(room, V, wall, np.zeros(len(room), np.int64), 1)[0] < -0.75)
    calls = []
    real = topology._windings  # the sum itself (winding_numbers and auto_cull's cached sums call it)
    monkeypatch.setattr(topology, "_windings", lambda *a: calls.append(1) or real(*a))
    path = [np.array([0.01 * k, 0.0, 1.5]) for k in range(20)]  # 20 cm inside a 3 m room
    assert all(auto_cull(room, V, e) is True for e in path)
    assert len(calls) == 1
    out, back = np.array([4.0, 0.0, 1.5]), np.array([0.5, 0.0, 1.5])
    assert auto_cull(room, V, out) is False  # outside its box: no sum needed
    assert auto_cull(room, V, np.array([2.9, 0.0, 1.5])) is True  # near the wall: summed again
    assert not inside and auto_cull(room, V, wall) is False
    assert auto_cull(room, V, back) is True
    assert 2 <= len(calls) <= 4


def test_a_scene_of_many_meshes_keeps_every_mesh_s_topology(monkeypatch):
    """More meshes than the global caches hold (20 against 8): the second frame welds and matches no
    mesh again and finds every mesh's parts (they are kept on the meshes); a mesh changed in place is
    computed again; a pickled mesh leaves them behind."""
    import pickle

    from toolkit.raster import topology

    meshes = [Mesh(*_ico(1, 0.2, (2.0 + 0.5 * k, 0.0, 0.0))) for k in range(20)]
    sc = Scene(meshes=meshes)
    eye = np.zeros(3)
    build_primitives(sc, eye)
    calls = {"topology": 0, "parts": 0}
    real_t, real_p = topology._mesh_topology, topology.closed_parts
    monkeypatch.setattr(topology, "_mesh_topology", lambda *a: calls.__setitem__("topology", calls["topology"] + 1)
                        or real_t(*a))
    monkeypatch.setattr(topology, "closed_parts", lambda *a: calls.__setitem__("parts", calls["parts"] + 1)
                        or real_p(*a))
    n = len(build_primitives(sc, eye))
    assert calls == {"topology": 0, "parts": 0} and n < sum(len(m.faces) for m in meshes)
    meshes[3].vertices[:] += 0.01  # in place: that mesh only
    build_primitives(sc, eye)
    assert calls == {"topology": 1, "parts": 1}
    assert not any(k.startswith("_vstk_") for k in pickle.loads(pickle.dumps(meshes[0])).__dict__)
