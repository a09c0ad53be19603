"""Tracer: analytic shapes vs Open3D meshes, back faces, holes, multi-bounce mirrors, no NaN."""

import numpy as np
import trimesh

from toolkit.bake.mirror import normalize
from toolkit.bake.raycast import (STATUS_BACKFACE, STATUS_BOUNCES, STATUS_HIT, STATUS_MISS, MeshMirror, MeshShape,
                                  TraceScene, trace)
from toolkit.bake.shapes import Box, Cylinder, Dome, Rect


def _sphere_dirs(rng, n=2000):
    return normalize(rng.normal(size=(n, 3)))


def test_box_from_inside_hits_every_ray_on_its_faces(rng):
    box = Box(np.array([0.0, 0.0, 1.5]), (4.0, 3.0, 3.0))
    d = _sphere_dirs(rng)
    o = np.tile([0.3, -0.2, 1.0], (len(d), 1))
    res = trace(TraceScene([box]), o, d)
    assert (res.status == STATUS_HIT).all()
    p = res.position
    on_face = np.isclose(np.abs(p[:, 0]), 2.0) | np.isclose(np.abs(p[:, 1]), 1.5) | \
        np.isclose(p[:, 2], 0.0) | np.isclose(p[:, 2], 3.0)
    assert on_face.all()
    # inward normals: the ray arrives against them
    assert (np.sum(res.normal * d, axis=1) < 0).all()
    np.testing.assert_allclose(res.path_length, np.linalg.norm(p - o, axis=1), atol=1e-12)


def test_cylinder_arc_and_height_bound_the_hits(rng):
    cyl = Cylinder(np.zeros(3), 3.0, 2.0, arc_deg=(-90.0, 90.0))
    d = _sphere_dirs(rng)
    o = np.tile([0.0, 0.0, 1.0], (len(d), 1))
    res = trace(TraceScene([cyl]), o, d)
    hit = res.status == STATUS_HIT
    p = res.position[hit]
    az = np.degrees(np.arctan2(-p[:, 0], p[:, 1]))
    assert (np.abs(az) <= 90 + 1e-9).all() and (p[:, 2] >= -1e-9).all() and (p[:, 2] <= 2 + 1e-9).all()
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), 3.0, atol=1e-12)
    # half the azimuths times the band |elevation| < atan(1 / 3) (uniform directions: fraction sin)
    assert abs(hit.mean() - 0.5 * np.sin(np.arctan(1.0 / 3.0))) < 0.03


def test_mesh_dome_agrees_with_analytic_dome_within_chord_error(rng):
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=2.5)
    sphere.invert()  # normals inwards: the lit side faces the audience
    d = _sphere_dirs(rng)
    d = d[d[:, 2] > 0.05]
    o = np.tile([0.1, 0.2, 0.3], (len(d), 1))
    exact = trace(TraceScene([Dome(np.zeros(3), 2.5)]), o, d)
    mesh = trace(TraceScene([MeshShape.from_trimesh(sphere)]), o, d)
    both = (exact.status == STATUS_HIT) & (mesh.status == STATUS_HIT)
    assert both.mean() > 0.95
    edge = sphere.edges_unique_length.max()
    chord = 2.5 - np.sqrt(2.5 ** 2 - (edge / np.sqrt(3)) ** 2)
    radial = np.abs(np.linalg.norm(mesh.position[both], axis=1) - 2.5)
    assert radial.max() <= 1.05 * chord


def test_flipped_mesh_normals_give_backface_status_not_a_crash(rng):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=2.0)  # outward normals, seen from inside
    d = _sphere_dirs(rng, 500)
    o = np.zeros((len(d), 3))
    res = trace(TraceScene([MeshShape.from_trimesh(sphere)]), o, d)
    assert (res.status == STATUS_BACKFACE).all()
    assert (res.position == 0).all() and np.isfinite(res.path_length).all()


def test_mesh_with_a_hole_lets_rays_through(rng):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=2.0)
    sphere.invert()
    keep = sphere.triangles_center[:, 2] < 1.5  # cut a hole around the north pole
    holed = trimesh.Trimesh(sphere.vertices, sphere.faces[keep], process=False)
    d = _sphere_dirs(rng, 2000)
    res = trace(TraceScene([MeshShape.from_trimesh(holed)]), np.zeros((len(d), 3)), d)
    up = d[:, 2] > 0.8
    assert (res.status[up] == STATUS_MISS).all()
    assert (res.status[d[:, 2] < 0.5] == STATUS_HIT).all()


def test_two_plane_mirrors_bounce_twice_and_path_adds_up():
    # periscope: mirror 1 at x=0 turns +X into +Z, mirror 2 at z=2 turns +Z into +X, then the wall at x=3
    def quad(center, normal, size=1.0):
        n = normalize(np.asarray(normal, float))
        u = normalize(np.cross(n, [0.0, 1.0, 0.0]))
        v = np.cross(n, u)
        c = np.asarray(center, float)
        verts = np.array([c - u - v, c + u - v, c + u + v, c - u + v]) * 1.0
        verts = c + (verts - c) * size
        faces = np.array([[0, 1, 2], [0, 2, 3]])
        if np.dot(np.cross(verts[1] - verts[0], verts[2] - verts[0]), n) < 0:
            faces = faces[:, ::-1]
        return verts, faces

    v1, f1 = quad([1.0, 0.0, 0.0], [-1.0, 0.0, 1.0])
    v2, f2 = quad([1.0, 0.0, 2.0], [1.0, 0.0, -1.0])
    wall = Rect(np.array([3.0, 0.0, 2.0]), np.array([-1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), (4.0, 4.0))
    scene = TraceScene([wall], [MeshMirror(v1, f1), MeshMirror(v2, f2)])
    o = np.array([[0.0, 0.0, 0.0], [0.0, 0.1, 0.0]])
    d = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    res = trace(scene, o, d, require_mirror=True)
    assert (res.status == STATUS_HIT).all() and (res.bounces == 2).all()
    np.testing.assert_allclose(res.position[0], [3.0, 0.0, 2.0], atol=1e-9)
    np.testing.assert_allclose(res.path_length, 1.0 + 2.0 + 2.0, atol=1e-9)
    capped = trace(scene, o, d, max_bounces=1)
    assert (capped.status == STATUS_BOUNCES).all()


def test_first_hit_and_occluded_against_an_analytic_blocker(rng):
    """The public occlusion query: a small sphere (outside face lit) between the eye and a wall."""
    from toolkit.bake.raycast import first_hit, occluded
    from toolkit.bake.shapes import Sphere

    wall = Rect(np.array([0.0, 5.0, 0.0]), np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, 1.0]), (20.0, 20.0))
    ball = Sphere(np.array([0.0, 2.5, 0.0]), 0.5, inside=False)
    scene = TraceScene([wall, ball])
    eye = np.zeros(3)
    pts = np.column_stack([rng.uniform(-3, 3, 4000), np.full(4000, 5.0), rng.uniform(-3, 3, 4000)])
    hidden = occluded(scene, eye, pts)
    # from scratch: the segment eye -> p passes within 0.5 m of the ball's centre c (the foot of the
    # perpendicular lies inside the segment here)
    c = ball.center
    u = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    miss_dist = np.linalg.norm(c - (u @ c)[:, None] * u, axis=1)
    margin = np.abs(miss_dist - 0.5) > 1e-9
    assert (hidden == (miss_dist < 0.5))[margin].all()
    assert 0.02 < hidden.mean() < 0.5
    # the wall never hides its own points; an empty query is empty
    assert not occluded(TraceScene([wall]), eye, pts).any()
    assert occluded(scene, eye, np.zeros((0, 3))).shape == (0,)
    t, k, n = first_hit(scene, np.tile(eye, (3, 1)), np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 1.0], [0.0, -1.0, 0.0]]))
    np.testing.assert_allclose(t[:2], [2.0, 5.0 * np.sqrt(2.0)], atol=1e-12)
    assert k.tolist() == [1, 0, -1] and np.isinf(t[2])
    np.testing.assert_allclose(n[0], [0.0, -1.0, 0.0], atol=1e-12)


def test_joint_mesh_cast_matches_a_cast_per_mesh_in_one_cast_per_bounce(small_venue, monkeypatch):
    """Dome mesh + mirror mesh in one Embree scene: the result of casting each mesh on its own (the
    nearest refined hit of either), except on a few re-entry pixels at the mirror's rim."""
    from toolkit.bake import raycast as rc
    from toolkit.bake.cache import mesh_shapes, projector_key
    from toolkit.bake.rays import lens_rays, rays_to_world
    from toolkit.bake.scene import build_trace_scene

    venue, _ = small_venue("mirror-dome", size=(320, 180))
    scene = build_trace_scene(venue, geometry="mesh")
    p = venue.projectors[0]
    o, d, v = rays_to_world(p.world_from_projector(), lens_rays(p.lens, (320, 180)))
    casts = []
    real = rc.MeshGroup._cast
    monkeypatch.setattr(rc.MeshGroup, "_cast", lambda self, *a: casts.append(len(a[0])) or real(self, *a))
    joint = trace(scene, o, d, valid=v, require_mirror=True)
    assert casts[0] == v.sum() and sum(c == v.sum() for c in casts) == 1  # one cast for all rays, then fewer
    assert len([c for c in casts if c > 0.01 * v.sum()]) <= 2  # one per bounce (mirror, dome) for the bulk

    # the reference: each mesh in a scene of its own, nearest refined hit, as before the group
    monkeypatch.setattr(rc.TraceScene, "mesh_group", lambda self, shapes: None)
    per_mesh = trace(scene, o, d, valid=v, require_mirror=True)
    assert joint.status.size == per_mesh.status.size and (per_mesh.status == STATUS_HIT).mean() > 0.3
    assert np.mean(joint.status != per_mesh.status) < 1e-3
    same = (joint.status == STATUS_HIT) & (per_mesh.status == STATUS_HIT)
    assert np.abs(joint.position - per_mesh.position)[same].max() < 1e-5
    # and the cache never mixes the two: two meshes put 'mesh_cast' in the key
    import toolkit.bake.cache as cache

    assert mesh_shapes(venue, "mesh") == 2 and mesh_shapes(venue, "exact") == 0
    opts = {"geometry": "mesh", "max_bounces": 4}
    joint_key = projector_key(venue, p, opts)
    monkeypatch.setattr(cache, "mesh_shapes", lambda *a: 1)
    assert projector_key(venue, p, opts) != joint_key


def test_joint_cast_recasts_each_rejected_ray_past_its_own_hit():
    """A refined hit at t <= T_MIN is cast again from past it, twice at most, and every retry
    casts the rays still rejected by *their own* index (a second retry once took the first retry's
    subset positions as ray indices: another ray's origin), pushed past their own last hit."""
    from toolkit.bake import raycast as rc

    n = 6
    origins = np.arange(n, dtype=np.float64)[:, None] * np.array([1.0, 0.0, 0.0])
    dirs = np.tile([0.0, 0.0, 1.0], (n, 1))
    script = [np.array([0, 1, 0, 1, 1, 0], bool), np.array([0, 1, 0], bool), np.array([0], bool)]
    calls = []

    class Fake:
        def _cast(self, o, d, push):
            k = len(calls)
            calls.append((o[:, 0].copy(), push.copy()))
            m = o.shape[0]
            rejected = script[k]
            t = np.where(rejected, np.inf, 10.0 * (k + 1) + o[:, 0])  # which cast answered, which ray
            hit = ~rejected
            t_abs = np.where(rejected, 0.5 * (k + 1) + o[:, 0], 0.0)
            return (t, np.where(hit, 0, -1), np.zeros((m, 3)), np.zeros(m, np.int64), np.zeros((m, 2)), hit,
                    rejected, t_abs)

    t, k, _n, _f, _uv, hit = rc.MeshGroup.cast(Fake(), origins, dirs)
    assert [list(c[0]) for c in calls] == [[0, 1, 2, 3, 4, 5], [1, 3, 4], [3]]  # each ray's own origin
    np.testing.assert_allclose(calls[1][1], 0.5 + np.array([1, 3, 4]) + rc._EPS_PUSH)
    np.testing.assert_allclose(calls[2][1], 1.0 + 3 + rc._EPS_PUSH)  # past its own second hit
    np.testing.assert_allclose(t, [10, 21, 12, 33, 24, 15])
    assert hit.all() and (k == 0).all()
