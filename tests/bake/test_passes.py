"""Venue bakes: the example venues bake with asserted coverage, eq. 32 exactness, bad input, files."""

import numpy as np
import pytest

from tolerances import BAKE_ANALYTIC_M
from toolkit.bake.mirror import normalize
from toolkit.bake.passes import bake_projector, read_pass_files, write_pass_files
from toolkit.bake.plan import COUNTERS, reset_counters
from toolkit.bake.raycast import STATUS_BACKFACE, STATUS_HIT


def _check_clean(b):
    for arr in (b.world_position, b.surface_normal, b.path_length):
        assert np.isfinite(arr).all()
        assert (arr[~b.hit] == 0).all()
    assert (b.surface_id[~b.hit] == -1).all()


def test_mirror_dome_venue_matches_eq32_within_1e5(small_venue):
    venue, _ = small_venue("mirror-dome")
    proj = venue.projectors[0]
    b = bake_projector(venue, proj)
    _check_clean(b)
    mirror = venue.mirror_by_name(proj.mirror)
    dome = venue.surfaces[0]
    c, r = np.asarray(mirror.center), mirror.radius_m
    o, d_rad = (np.asarray(dome.center) - c) / r, dome.radius_m / r
    p = (proj.position() - c) / r if callable(getattr(proj, "position", None)) else None
    if p is None:
        p = (proj.world_from_projector()[:3, 3] - c) / r
    # the pixel rays, independently: K^-1 (u + 0.5, v + 0.5, 1) rotated to the world
    k = proj.lens.camera_matrix(proj.resolution)
    w, h = proj.resolution
    u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    rays = np.stack([(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], np.ones_like(u)], -1)
    rays = normalize(rays @ proj.world_from_projector()[:3, :3].T)[b.hit]
    bb = rays @ p
    t = -bb - np.sqrt(bb * bb - (p @ p - 1.0))
    n = p + t[:, None] * rays
    i = n - p
    rh = normalize(i - 2 * np.sum(i * n, 1)[:, None] * n)
    rr = np.sum(rh * (o - n), 1)
    r2 = rr + np.sqrt(d_rad ** 2 - np.sum((rr[:, None] * rh + n - o) ** 2, 1))
    s = c + r * (r2[:, None] * rh + n)
    assert np.abs(b.world_position[b.hit] - s).max() < BAKE_ANALYTIC_M
    assert np.abs(b.path_length[b.hit] - r * (r2 + np.linalg.norm(i, axis=1))).max() < BAKE_ANALYTIC_M
    st = b.stats()
    assert 45 < st["hit_pct"] < 70 and 55 < st["mirror_pct"] < 80
    assert 1.0 < st["min_path_m"] < st["max_path_m"] < 2 * dome.radius_m + 1.0


@pytest.mark.parametrize("name, lo, hi", [
    ("fisheye-dome", 43.0, 46.0),      # the 180-degree image circle inscribed in a 16:9 picture: pi*9/64
    ("room-mapping", 80.0, 100.0),
    ("panorama", 85.0, 100.0),
    ("cave", 85.0, 100.0),
])
def test_example_venues_bake_with_plausible_coverage(small_venue, name, lo, hi):
    venue, _ = small_venue(name)
    hits = []
    for proj in venue.projectors:
        b = bake_projector(venue, proj)
        _check_clean(b)
        assert not b.warnings
        hits.append(b.stats()["hit_pct"])
        lit = b.surface_normal[b.hit]
        np.testing.assert_allclose(np.linalg.norm(lit, axis=1), 1.0, atol=1e-9)
    assert lo <= np.mean(hits) <= hi, hits


def test_exact_and_mesh_geometry_agree_within_tessellation(small_venue):
    venue, _ = small_venue("panorama", size=(80, 45))
    p = venue.projectors[1]
    a = bake_projector(venue, p, geometry="exact")
    m = bake_projector(venue, p, geometry="mesh")
    both = a.hit & m.hit
    assert both.mean() > 0.95
    seg = venue.surfaces[0].segments
    r = venue.surfaces[0].radius_m
    chord = r * (1 - np.cos(np.pi / seg))  # `segments` count the whole circle
    radial = np.abs(np.hypot(m.world_position[both][:, 0] - venue.surfaces[0].center[0],
                             m.world_position[both][:, 1] - venue.surfaces[0].center[1]) - r)
    assert radial.max() <= chord * 1.01


def test_projector_that_sees_nothing_is_masked_with_a_message(small_venue):
    def away(d):
        d["projectors"][0]["pose"] = {"position": [0, 0, 50.0], "look_at": [0, 0, 60.0], "up": [0, 1, 0]}
    venue, _ = small_venue("cave", edit=away)
    b = bake_projector(venue, venue.projectors[0])
    assert not b.hit.any()
    assert any("lights no surface" in w for w in b.warnings)
    _check_clean(b)


def test_mirror_behind_the_projector_is_masked_with_a_message(small_venue):
    def turn(d):
        d["projectors"][0]["pose"]["look_at"] = [0.0, 2.0, 0.4]
    venue, _ = small_venue("mirror-dome", edit=turn)
    b = bake_projector(venue, venue.projectors[0])
    assert not b.hit.any() and not b.mirror_ok.any()
    assert any("no pixel reaches its mirror" in w for w in b.warnings)


def test_flipped_mesh_normals_are_reported(small_venue):
    def flip(d):
        d["surfaces"][0]["flip_normals"] = True
    venue, _ = small_venue("room-mapping", edit=flip)
    b = bake_projector(venue, venue.projectors[1])
    assert (b.status == STATUS_BACKFACE).mean() > 0.9
    assert any("back side" in w for w in b.warnings)


def test_undeclared_effects_are_never_computed(small_venue):
    def plain(d):
        d["effects"] = []
    venue, _ = small_venue("mirror-dome", edit=plain)
    reset_counters()
    b = bake_projector(venue, venue.projectors[0])
    for effect in ("mirror", "incidence", "npp", "lens_distortion"):
        assert COUNTERS[effect] == 0, effect
    assert b.cos_incidence is None and b.mirror_normal is None
    assert COUNTERS["bake:proj"] == 1
    venue2, _ = small_venue("mirror-dome", file="full.json")
    reset_counters()
    b2 = bake_projector(venue2, venue2.projectors[0])
    assert COUNTERS["mirror"] == 1 and COUNTERS["incidence"] == 1 and b2.has_mirror


def test_pass_files_round_trip(small_venue, tmp_path):
    venue, _ = small_venue("mirror-dome", size=(40, 24))
    b = bake_projector(venue, venue.projectors[0])
    paths = write_pass_files(b, tmp_path / "out")
    assert sorted(paths) == sorted(["world_position", "surface_normal", "mirror_normal", "path_length", "surface_id"])
    r = read_pass_files(tmp_path / "out")
    assert (r.hit == b.hit).all() and (r.status == b.status).all() and (r.surface_id == b.surface_id).all()
    assert np.abs(r.world_position - b.world_position).max() < 1e-6
    assert np.abs(r.mirror_point - b.mirror_point).max() < 1e-6 and (r.mirror_ok == b.mirror_ok).all()
    np.testing.assert_allclose(r.cos_incidence, b.cos_incidence, atol=1e-6)
    assert r.status[b.hit].tolist() == [STATUS_HIT] * int(b.hit.sum())


def test_chunked_trace_equals_one_piece_and_reports_progress(small_venue, monkeypatch):
    import toolkit.bake.passes as passes_mod

    venue, _ = small_venue("mirror-dome", size=(64, 36))
    whole = bake_projector(venue, venue.projectors[0])
    monkeypatch.setattr(passes_mod, "CHUNK_RAYS", 500)
    seen = []
    parts = bake_projector(venue, venue.projectors[0], progress=seen.append)
    assert len(seen) == 5 and seen[-1] == 1.0 and seen == sorted(seen)
    for a, b in ((whole.world_position, parts.world_position), (whole.status, parts.status),
                 (whole.mirror_point, parts.mirror_point), (whole.path_length, parts.path_length)):
        np.testing.assert_array_equal(a, b)


def test_venue_mesh_mirror_agrees_with_the_analytic_mirror_within_chord_error(small_venue):
    from toolkit.bake.raycast import MeshMirror, TraceScene
    from toolkit.bake.scene import build_trace_scene
    from toolkit.venue.geometry import mirror_mesh

    venue, _ = small_venue("mirror-dome", size=(96, 54))
    proj = venue.projectors[0]
    exact = build_trace_scene(venue)
    m = venue.mirrors[0]
    mesh = mirror_mesh(m, venue.base_dir)
    tri = mesh.triangles
    a, b, c = (np.linalg.norm(tri[:, i] - tri[:, j], axis=1) for i, j in ((1, 2), (2, 0), (0, 1)))
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    ok = area > 1e-14
    circ = (a[ok] * b[ok] * c[ok] / (4 * area[ok])).max()
    chord = m.radius_m - np.sqrt(m.radius_m ** 2 - min(circ, m.radius_m) ** 2)
    meshed = TraceScene(exact.surfaces, [MeshMirror(np.asarray(mesh.vertices), np.asarray(mesh.faces), name=m.name,
                                                    vertex_normals=np.asarray(mesh.vertex_normals))])
    ea = bake_projector(venue, proj, scene=exact)
    mb = bake_projector(venue, proj, scene=meshed)
    both = ea.mirror_ok & mb.mirror_ok
    assert both.sum() > 0.97 * ea.mirror_ok.sum()
    radial = np.abs(np.linalg.norm(mb.mirror_point[both] - np.asarray(m.center), axis=1) - m.radius_m)
    assert radial.max() <= chord * (1 + 1e-6), (radial.max(), chord)
    # and the lit dome points stay within a few centimetres (normal interpolation error x throw)
    lit = ea.hit & mb.hit
    assert np.median(np.linalg.norm(ea.world_position[lit] - mb.world_position[lit], axis=1)) < 0.02


def test_kannala_brandt_fisheye_venue_bakes(small_venue):
    def kb(d):
        d["projectors"][0]["lens"] = {"type": "fisheye",
                                      "kannala_brandt": {"fx": 28.0, "fy": 28.0, "cx": 79.5, "cy": 44.5,
                                                         "k": [0.01, 0.0, 0.0, 0.0]}}
    venue, _ = small_venue("fisheye-dome", edit=kb)
    b = bake_projector(venue, venue.projectors[0])
    _check_clean(b)
    # theta_d = r / 28 px reaches 90 degrees at r ~ 44 px: the whole 90-row picture height
    assert 35.0 < b.stats()["hit_pct"] < 55.0
    u = np.argwhere(b.hit)
    assert abs(u[:, 1].mean() - 79.5) < 2 and abs(u[:, 0].mean() - 44.5) < 2  # centred on the principal point


@pytest.mark.parametrize("geometry", ["exact", "mesh"])
def test_a_bake_traced_on_threads_is_the_serial_bake_to_the_bit(small_venue, monkeypatch, geometry):
    """From PARALLEL_RAYS rays on, the rays are traced in one part per core on threads (here from 1000
    rays on, two threads, twelve parts): every pass is the serial trace's, bit for bit, and the progress reaches 1."""
    import toolkit.bake.passes as passes
    from toolkit.bake.scene import build_trace_scene

    venue, _ = small_venue("mirror-dome", size=(160, 90))
    p = venue.projectors[0]
    monkeypatch.setattr(passes, "PARALLEL_RAYS", 1 << 40)
    serial = bake_projector(venue, p, scene=build_trace_scene(venue, geometry=geometry))
    monkeypatch.setattr(passes, "PARALLEL_RAYS", 1000)
    monkeypatch.setattr("toolkit.projection.maps.THREADS", 2)
    # two threads holding 2400 rays at most together: 12 parts of 1200, queued
    monkeypatch.setattr(passes, "CHUNK_RAYS", 2400)
    seen = []
    threaded = bake_projector(venue, p, scene=build_trace_scene(venue, geometry=geometry), progress=seen.append)
    assert seen and seen[-1] == 1.0 and seen == sorted(seen) and len(seen) == 12
    assert serial.hit.mean() > 0.3
    for f in ("world_position", "surface_normal", "surface_id", "path_length", "status", "hit", "mirror_normal"):
        a, b = getattr(serial, f), getattr(threaded, f)
        assert (a is None and b is None) or np.array_equal(a, b), f
