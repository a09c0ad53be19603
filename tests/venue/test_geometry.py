"""Tessellation of venue surfaces and mirrors, mesh files with unit and up-axis conversion."""

from __future__ import annotations

import numpy as np
import pytest

from toolkit.venue import schema as S
from toolkit.venue.geometry import UP_AXIS_ROTATIONS, mirror_mesh, rotation_z_to, surface_mesh
from toolkit.venue.meshfiles import MeshFileError


def _facing(mesh, point):
    """Fraction of faces whose normal points towards ``point``."""
    c = mesh.triangles_center
    return float(np.mean(np.sum(mesh.face_normals * (np.asarray(point) - c), axis=1) > 0))


def test_full_dome_area_and_inward_normals():
    m = surface_mesh(S.DomeSurface(type="dome", name="d", center=(1, 2, 3), radius_m=2.5))
    assert m.area == pytest.approx(2 * np.pi * 2.5**2, rel=2e-3)
    assert _facing(m, (1, 2, 3)) == 1.0
    np.testing.assert_allclose(m.bounds, [[-1.5, -0.5, 3], [3.5, 4.5, 5.5]], atol=1e-9)
    r = np.linalg.norm(m.vertices - (1, 2, 3), axis=1)
    np.testing.assert_allclose(r, 2.5, atol=1e-12)


def test_truncated_tilted_dome():
    s = S.DomeSurface(type="dome", name="d", radius_m=1.0, tilt_deg=30.0, elevation_deg=(20.0, 70.0))
    m = surface_mesh(s)
    want = 2 * np.pi * (np.sin(np.radians(70)) - np.sin(np.radians(20)))
    assert m.area == pytest.approx(want, rel=3e-3)
    axis = s.axis()
    np.testing.assert_allclose(axis, [0, -0.5, np.sqrt(3) / 2], atol=1e-12)
    elev = np.degrees(np.arcsin(np.clip(m.vertices @ axis, -1, 1)))
    assert elev.min() == pytest.approx(20.0, abs=1e-9) and elev.max() == pytest.approx(70.0, abs=1e-9)
    assert _facing(m, (0, 0, 0)) == 1.0


def test_sphere_inside_and_outside():
    inside = surface_mesh(S.SphereSurface(type="sphere", name="s", radius_m=1.0))
    outside = surface_mesh(S.SphereSurface(type="sphere", name="s", radius_m=1.0, inside=False))
    assert inside.area == pytest.approx(4 * np.pi, rel=2e-3)
    assert _facing(inside, (0, 0, 0)) == 1.0 and _facing(outside, (0, 0, 0)) == 0.0
    assert inside.is_watertight and outside.is_watertight  # no seam: the azimuth wraps, the poles are one vertex
    assert outside.volume == pytest.approx(4 / 3 * np.pi, rel=5e-3)
    assert inside.volume == pytest.approx(-outside.volume)  # inward winding: negative signed volume


def test_cylinder_arc():
    s = S.CylinderSurface(type="cylinder", name="c", center=(0, 0, 0.2), radius_m=4.0, height_m=2.5, arc_deg=(-90, 90))
    m = surface_mesh(s)
    assert m.area == pytest.approx(np.pi * 4.0 * 2.5, rel=1e-3)
    az = np.degrees(np.arctan2(-m.vertices[:, 0], m.vertices[:, 1]))  # 0 = +Y, counter-clockwise about +Z
    assert az.min() == pytest.approx(-90, abs=1e-9) and az.max() == pytest.approx(90, abs=1e-9)
    assert m.vertices[:, 1].min() > -1e-9  # the arc is the +Y half
    np.testing.assert_allclose([m.vertices[:, 2].min(), m.vertices[:, 2].max()], [0.2, 2.7])
    c = m.triangles_center
    inward = np.sum(m.face_normals[:, :2] * -c[:, :2], axis=1) > 0
    assert inward.all()


def test_plane_frame():
    s = S.PlaneSurface(type="plane", name="p", center=(0, 1.5, 1.5), normal=(0, -2, 0), up=(0, 0, 1), size_m=(3, 2))
    m = surface_mesh(s)
    np.testing.assert_allclose(m.face_normals, [[0, -1, 0]] * 2, atol=1e-12)
    assert m.area == pytest.approx(6.0)
    np.testing.assert_allclose(m.bounds, [[-1.5, 1.5, 0.5], [1.5, 1.5, 2.5]], atol=1e-12)
    # vertex 1 is bottom-right as seen from the lit side: right = up x normal = +X
    np.testing.assert_allclose(m.vertices[1], [1.5, 1.5, 0.5], atol=1e-12)


def test_box_inside():
    m = surface_mesh(S.BoxSurface(type="box", name="b", center=(0, 0, 1), size_m=(2, 3, 2)))
    assert m.area == pytest.approx(2 * (6 + 4 + 6))
    assert m.is_watertight and m.volume == pytest.approx(-12.0)
    assert _facing(m, (0, 0, 1)) == 1.0


def test_mirror_cap():
    mir = S.SphereMirror(type="sphere", name="m", center=(0, -2, 0.4), radius_m=0.25,
                         cap=S.MirrorCap(axis=(0, 2, 0), half_angle_deg=70))
    m = mirror_mesh(mir)
    u = (m.vertices - (0, -2, 0.4)) / 0.25
    ang = np.degrees(np.arccos(np.clip(u @ [0, 1, 0], -1, 1)))
    assert ang.max() == pytest.approx(70, abs=1e-9)
    assert m.area == pytest.approx(2 * np.pi * 0.25**2 * (1 - np.cos(np.radians(70))), rel=3e-3)
    assert _facing(m, (0, -2, 0.4)) == 0.0  # a convex mirror faces outwards


def test_rotation_z_to():
    for a in ([0, 0, 1], [0, 0, -1], [1, 2, 3], [0, 1, 0]):
        r = rotation_z_to(a)
        np.testing.assert_allclose(r @ [0, 0, 1], np.asarray(a) / np.linalg.norm(a), atol=1e-12)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)


@pytest.mark.parametrize("up", list(UP_AXIS_ROTATIONS))
def test_up_axis_rotations(up):
    r = UP_AXIS_ROTATIONS[up]
    axis = {"X": 0, "Y": 1, "Z": 2}[up[1]]
    v = np.zeros(3)
    v[axis] = 1.0 if up[0] == "+" else -1.0
    np.testing.assert_allclose(r @ v, [0, 0, 1], atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_mesh_units_up_axis_and_transform(tmp_path):
    # one triangle in centimetres with +Y up: file (100, 200, 0) is 1 m along x, 2 m up
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 100 0 0\nv 100 200 0\nf 1 2 3\n")
    s = S.MeshSurface(type="mesh", name="t", file="t.obj", unit="cm", up_axis="+Y",
                      transform=((1, 0, 0, 5), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)))
    m = surface_mesh(s, tmp_path)
    np.testing.assert_allclose(m.vertices, [[5, 0, 0], [6, 0, 0], [6, 0, 2]], atol=1e-12)
    # winding kept: file normal +Z (towards the viewer of the file) becomes -Y
    np.testing.assert_allclose(m.face_normals[0], [0, -1, 0], atol=1e-12)
    flipped = surface_mesh(s.model_copy(update={"flip_normals": True}), tmp_path)
    np.testing.assert_allclose(flipped.face_normals[0], [0, 1, 0], atol=1e-12)


def test_shipped_room_mesh():
    from pathlib import Path

    from toolkit.venue import load_venue
    from toolkit.venue.geometry import venue_meshes

    root = Path(__file__).resolve().parents[2]
    assert (root / "venues/meshes/room.obj").stat().st_size < 300_000
    v = load_venue(root / "venues/room-mapping.yaml")
    (room,), _ = venue_meshes(v)
    np.testing.assert_allclose(room.bounds, [[-4, -1, 0], [4, 3, 3]], atol=1e-6)
    wall = room.triangles_center[:, 1] > 3 - 1e-6
    np.testing.assert_allclose(room.face_normals[wall], np.tile([0, -1, 0], (wall.sum(), 1)), atol=1e-9)


def test_mesh_garbage_is_malformed(tmp_path):
    (tmp_path / "t.off").write_text("OFF\n3 1 0\n0 0 0\n1 0 0\nbanana\n3 0 1 2\n")
    with pytest.raises(MeshFileError):
        surface_mesh(S.MeshSurface(type="mesh", name="t", file="t.off"), tmp_path)


@pytest.mark.parametrize("ext, kwargs", [("obj", {}), ("ply", {"encoding": "binary"}), ("ply", {"encoding": "ascii"}),
                                         ("stl", {}), ("stl_ascii", {}), ("off", {}), ("glb", {})])
def test_mesh_formats_round_trip_and_header_face_counts(tmp_path, ext, kwargs):
    import trimesh

    from toolkit.venue.meshfiles import count_faces

    box = trimesh.creation.box(extents=(1, 2, 3))
    suffix = "stl" if ext == "stl_ascii" else ext
    path = tmp_path / f"box.{suffix}"
    box.export(path, file_type=ext, **kwargs)
    assert count_faces(path) == 12
    m = surface_mesh(S.MeshSurface(type="mesh", name="b", file=path.name, unit="mm"), tmp_path)
    assert len(m.faces) == 12
    np.testing.assert_allclose(m.extents, [0.001, 0.002, 0.003], atol=1e-9)
