"""Analytic spherical mirror (eq. 32): exact hits, reflection, the usable cap, masks, no NaN."""

import numpy as np
import pytest
import trimesh

from tolerances import BAKE_ANALYTIC_M
from toolkit.bake.mirror import GRAZE_COS, cap_mask, normalize, reflect, sphere_mirror_bounce
from toolkit.bake.raycast import (STATUS_HIT, STATUS_MISS, STATUS_NO_MIRROR, STATUS_OUTSIDE_CAP, MeshMirror, TraceScene,
                                  trace)
from toolkit.bake.rays import LensRays, pinhole_dirs, rays_to_world
from toolkit.bake.shapes import Dome, SphereMirror

MIRROR_C = np.array([0.0, -1.9, 0.35])
MIRROR_R = 0.3
DOME_R = 2.5
PROJ = np.array([0.0, -0.6, 0.45])


def look_at(position, target, up=(0.0, 0.0, 1.0)):
    fwd = normalize(np.asarray(target, float) - position)
    right = normalize(np.cross(fwd, up))
    down = np.cross(fwd, right)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, down, fwd, position
    return m


def projector_rays(size=(160, 90), throw=0.8, target=MIRROR_C, position=PROJ):
    w, h = size
    k = np.array([[throw * w, 0, w / 2], [0, throw * w, h / 2], [0, 0, 1.0]])
    dirs, valid = pinhole_dirs(k, size)
    return rays_to_world(look_at(position, target), LensRays(np.zeros_like(dirs), dirs, valid))


def bourke_mirror_dome(dirs_world):
    """Independent eq. 32 in the mirror's unit frame (textbook quadratic, no shared code)."""
    p = (PROJ - MIRROR_C) / MIRROR_R
    o = (np.zeros(3) - MIRROR_C) / MIRROR_R
    d_rad = DOME_R / MIRROR_R
    b = dirs_world @ p
    t = -b - np.sqrt(b * b - (p @ p - 1.0))
    n = p + t[:, None] * dirs_world                       # mirror normal = mirror point (unit sphere)
    i = n - p                                             # (32a)
    r_hat = i - 2.0 * np.sum(i * n, axis=1)[:, None] * n  # (32b)
    r_hat /= np.linalg.norm(r_hat, axis=1)[:, None]
    r = np.sum(r_hat * (o - n), axis=1)                    # (32c)
    r2 = r + np.sqrt(d_rad ** 2 - np.sum((r[:, None] * r_hat + n - o) ** 2, axis=1))
    v = (r2[:, None] * r_hat + n - o) / d_rad             # (32d)
    s_world = DOME_R * v + np.zeros(3)
    path = MIRROR_R * (r2 + np.linalg.norm(i, axis=1))    # (32e) numerator
    return s_world, path, n * MIRROR_R + MIRROR_C


def test_mirror_dome_matches_bourke_eq32_within_1e5():
    o, d, v = projector_rays()
    res = trace(TraceScene([Dome(np.zeros(3), DOME_R)], [SphereMirror(MIRROR_C, MIRROR_R)]), o, d,
                require_mirror=True, valid=v)
    hit = res.status == STATUS_HIT
    assert hit.sum() > 1000
    s_ref, path_ref, m_ref = bourke_mirror_dome(d[hit])
    assert np.abs(res.position[hit] - s_ref).max() < BAKE_ANALYTIC_M
    assert np.abs(res.path_length[hit] - path_ref).max() < BAKE_ANALYTIC_M
    assert np.abs(res.mirror_point[hit] - m_ref).max() < BAKE_ANALYTIC_M
    # every hit lies on the dome's upper half
    assert np.abs(np.linalg.norm(res.position[hit], axis=1) - DOME_R).max() < 1e-9
    assert res.position[hit][:, 2].min() >= -1e-9
    for arr in res[1:]:
        assert np.isfinite(arr).all()


def test_reflection_keeps_the_angle_and_flips_the_normal_part(rng):
    d = normalize(rng.normal(size=(100, 3)))
    n = normalize(rng.normal(size=(100, 3)))
    r = reflect(d, n)
    np.testing.assert_allclose(np.sum(r * n, 1), -np.sum(d * n, 1), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), 1.0, atol=1e-12)


def test_cap_mask_and_outside_cap_rays_are_masked():
    o, d, v = projector_rays()
    # usable cap: 40 degrees around the direction that faces the projector
    axis = normalize(PROJ - MIRROR_C)
    res = trace(TraceScene([Dome(np.zeros(3), DOME_R)], [SphereMirror(MIRROR_C, MIRROR_R, axis, 40.0)]), o, d,
                require_mirror=True, valid=v)
    outside = res.status == STATUS_OUTSIDE_CAP
    assert outside.sum() > 100
    ang = np.degrees(np.arccos(np.clip(normalize(res.mirror_point[outside] - MIRROR_C) @ axis, -1, 1)))
    assert ang.min() > 40.0 - 1e-6
    assert not res.mirror_ok[outside].any()
    assert (res.position[outside] == 0).all() and (res.path_length[outside] == 0).all()
    assert cap_mask(MIRROR_C + MIRROR_R * axis[None], MIRROR_C, axis, 40.0).all()


def test_grazing_ray_origin_inside_and_behind_are_masked():
    c, r = np.zeros(3), 1.0
    o = np.array([[-5.0, 1.0 - 1e-9, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 5.0], [0.0, 0.0, 5.0]])
    d = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    b = sphere_mirror_bounce(o, d, c, r)
    assert b.grazing[0] and not b.hit[0]          # tangent: cos ~ 4e-5 < GRAZE_COS
    assert not b.hit[1]                           # origin inside the mirror
    assert not b.hit[2]                           # mirror behind the ray
    assert b.hit[3] and b.in_cap[3]
    np.testing.assert_allclose(b.reflected[3], [0, 0, 1], atol=1e-12)
    for arr in b:
        assert np.isfinite(arr).all()
    assert GRAZE_COS == 1e-3


def test_mirror_behind_projector_masks_everything():
    o, d, v = projector_rays(target=PROJ + np.array([0.0, 1.0, 0.0]))  # looks away from the mirror
    res = trace(TraceScene([Dome(np.zeros(3), DOME_R)], [SphereMirror(MIRROR_C, MIRROR_R)]), o, d,
                require_mirror=True, valid=v)
    assert not (res.status == STATUS_HIT).any()
    assert np.isin(res.status, [STATUS_NO_MIRROR, STATUS_MISS]).all()
    assert (res.status == STATUS_NO_MIRROR).sum() > 1000
    assert not res.mirror_ok.any()


@pytest.mark.parametrize("subdivisions", [4, 5])
def test_mesh_mirror_agrees_with_analytic_sphere_within_chord_error(subdivisions):
    o, d, v = projector_rays()
    dome = Dome(np.zeros(3), DOME_R)
    exact = trace(TraceScene([dome], [SphereMirror(MIRROR_C, MIRROR_R)]), o, d, require_mirror=True, valid=v)
    ico = trimesh.creation.icosphere(subdivisions=subdivisions, radius=MIRROR_R)
    ico.apply_translation(MIRROR_C)
    # chord error of the tessellation: largest sagitta (the circumradius of the biggest triangle)
    tri = ico.triangles
    a, b, c = (np.linalg.norm(tri[:, i] - tri[:, j], axis=1) for i, j in ((1, 2), (2, 0), (0, 1)))
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    circ = (a * b * c / (4 * area)).max()
    chord = MIRROR_R - np.sqrt(MIRROR_R ** 2 - circ ** 2)
    mesh = trace(TraceScene([dome], [MeshMirror(ico.vertices, ico.faces, vertex_normals=ico.vertex_normals)]),
                 o, d, require_mirror=True, valid=v)
    both = (exact.status == STATUS_HIT) & (mesh.status == STATUS_HIT)
    assert both.sum() > 0.98 * (exact.status == STATUS_HIT).sum()
    # the mesh mirror point is off the sphere by at most the chord error ...
    radial = np.abs(np.linalg.norm(mesh.mirror_point[both] - MIRROR_C, axis=1) - MIRROR_R)
    assert radial.max() <= chord * (1 + 1e-6)
    # ... and, along the ray, by at most chord / cos(incidence)
    cos_i = -np.sum(d[both] * exact.mirror_normal[both], axis=1)
    along = np.linalg.norm(mesh.mirror_point[both] - exact.mirror_point[both], axis=1)
    assert (along * cos_i).max() <= 1.1 * chord  # first order in the tilt; 10 % for the curvature
    # the lit dome points converge with the tessellation (interpolated normals): median under 8 mm / 2 mm
    med = np.median(np.linalg.norm(mesh.position[both] - exact.position[both], axis=1))
    assert med < {4: 8e-3, 5: 2e-3}[subdivisions]
