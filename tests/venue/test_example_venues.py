"""The example venues describe what they claim (checked with plain geometry, no bake)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from toolkit.venue import load_venue

VENUES = Path(__file__).resolve().parents[2] / "venues"


def _v(name):
    return load_venue(VENUES / f"{name}.yaml")


def _corner_rays(p):
    w, h = p.resolution
    k = p.lens.camera_matrix(p.resolution)
    m = p.world_from_projector()
    px = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1], [w / 2, h / 2, 1]], dtype=float)
    d = np.linalg.solve(k, px.T).T @ m[:3, :3].T
    return m[:3, 3], d / np.linalg.norm(d, axis=1, keepdims=True)


def test_mirror_dome_is_bourkes_setup():
    v = _v("mirror-dome")
    dome, mirror, p = v.surfaces[0], v.mirrors[0], v.projectors[0]
    assert dome.type == "dome" and 2.0 <= dome.radius_m <= 3.0 and mirror.type == "sphere"
    c = np.asarray(dome.center)
    for point in (np.asarray(mirror.center), p.position):
        assert np.linalg.norm(point - c) < dome.radius_m and point[2] >= c[2]  # inside the dome
    assert np.hypot(*(np.asarray(mirror.center) - c)[:2]) > 0.7 * dome.radius_m  # near the dome's edge
    fwd = p.world_from_projector()[:3, 2]
    assert abs(fwd[2]) < 1e-9  # looks horizontally ...
    to_mirror = np.asarray(mirror.center) - p.position
    assert np.degrees(np.arccos(fwd @ to_mirror / np.linalg.norm(to_mirror))) < 1.0  # ... at the mirror
    assert p.mirror == mirror.name and "mirror" in v.effects


def test_fisheye_dome_lens_on_the_tilted_axis():
    v = _v("fisheye-dome")
    dome, p = v.surfaces[0], v.projectors[0]
    assert dome.tilt_deg != 0 and p.lens.type == "fisheye" and "fov=180" in p.lens.model
    np.testing.assert_allclose(p.position, dome.center, atol=1e-9)
    np.testing.assert_allclose(p.world_from_projector()[:3, 2], dome.axis(), atol=1e-6)


def test_room_mapping_three_overlapping_projectors():
    v = _v("room-mapping")
    assert len(v.projectors) == 3 and v.surfaces[0].type == "mesh"
    spans = []
    for p in v.projectors:
        o, d = _corner_rays(p)
        x = o[0] + d[:4, 0] * (3.0 - o[1]) / d[:4, 1]  # where the picture corners meet the wall plane y = 3
        spans.append((x.min(), x.max()))
    spans.sort()
    for (a0, a1), (b0, b1) in zip(spans, spans[1:]):
        assert b0 < a1, spans  # neighbours overlap (edge blending)
    assert spans[0][0] <= -4.0 and spans[-1][1] >= 4.0  # together they cover the 8 m wall


def test_panorama_array_covers_the_arc():
    v = _v("panorama")
    screen = v.surfaces[0]
    assert screen.type == "cylinder" and len(v.projectors) >= 3
    yaws = sorted(p.pose.yaw_deg for p in v.projectors)
    fov = v.projectors[0].lens.fov_deg_for(v.projectors[0].resolution)["horizontal"]
    assert yaws[0] - fov / 2 <= screen.arc_deg[0] and yaws[-1] + fov / 2 >= screen.arc_deg[1]
    assert all(b - a < fov for a, b in zip(yaws, yaws[1:]))  # neighbours overlap


@pytest.mark.parametrize("wall", ["front", "left", "right", "floor"])
def test_cave_each_wall_has_a_projector_aimed_at_it(wall):
    v = _v("cave")
    s = v.surface_by_name(wall)
    p = v.projector_by_name(wall)
    o, d = _corner_rays(p)
    n = np.asarray(s.normal, dtype=float)
    t = (np.asarray(s.center) - o) @ n / (d[4] @ n)
    hit = o + t * d[4]
    assert t > 0 and d[4] @ n < 0  # the picture centre lands on the lit side
    assert np.all(np.abs(hit - s.center) <= 1.5 + 1e-9)
    assert v.viewer.tracking is not None and v.viewer.tracking.port.startswith("socket://")
