"""``vstk validate``: exit 0 for valid venues, exit 2 with one ``FILE:LINE:COL: key.path: ...`` line otherwise.

Each bad-input case of the venue format has a row here, run through the ``run_cli`` fixture.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
VENUES = sorted((REPO / "venues").glob("*.yaml"))

DOME = "  - type: dome\n    name: dome\n    center: [0, 0, 0]\n    radius_m: 2.5\n"
POSE = "      position: [0, -0.9, 0.4]\n      look_at: [0, -2, 0.4]\n      up: [0, 0, 1]\n"

# (id, old text, new text, key path, message fragment, expected (line, col) or None)
CASES = [
    ("yaml-syntax", "radius_m: 2.5", "radius_m: [2.5", "(document)", "YAML syntax error", None),
    ("yaml-tab-indent", "    radius_m: 2.5", "\tradius_m: 2.5", "(document)", "YAML syntax error", None),
    ("unknown-key", "radius_m: 2.5", "radius: 2.5", "surfaces[0].radius", "did you mean 'radius_m'?", (7, 5)),
    ("unknown-top-key", "viewer:", "veiwer:", "veiwer", "did you mean 'viewer'?", (26, 1)),
    ("unknown-lens-key", "throw_ratio: 1.8", "throw: 1.8", "projectors[0].lens.throw", "did you mean 'throw_ratio'?", (23, 7)),
    ("unknown-type", "type: dome", "type: doom", "surfaces[0].type", "did you mean 'dome'?", (4, 5)),
    ("missing-type", "type: pinhole\n", "", "projectors[0].lens.type", "missing required key 'type'", None),
    ("missing-key", "    radius_m: 2.5\n", "", "surfaces[0].radius_m", "missing required key 'radius_m'", (4, 5)),
    ("wrong-type-str", "radius_m: 2.5", "radius_m: big", "surfaces[0].radius_m", "expected a number, got the string 'big'", (7, 5)),
    ("wrong-type-bool", "radius_m: 2.5", "radius_m: true", "surfaces[0].radius_m", "expected a number, got true", None),
    ("wrong-type-list", "brightness: {lumens: 3000}", "brightness: [3000]", "projectors[0].brightness", "expected a mapping", None),
    ("wrong-type-name", "name: proj", "name: 12", "projectors[0].name", "expected a string", None),
    ("wrong-length", "center: [0, 0, 0]", "center: [0, 0]", "surfaces[0].center", "has 2 items", (6, 5)),
    ("nan", "radius_m: 2.5", "radius_m: .nan", "surfaces[0].radius_m", "not a finite number", (7, 5)),
    ("inf", "center: [0, 0, 0]", "center: [0, .inf, 0]", "surfaces[0].center[1]", "not a finite number", (6, 17)),
    ("minus-inf", "radius_m: 2.5", "radius_m: -.inf", "surfaces[0].radius_m", "not a finite number", None),
    ("quoted-nan", "radius_m: 2.5", "radius_m: 'NaN'", "surfaces[0].radius_m", "not a finite number", None),
    ("quoted-1e3", "lumens: 3000", "lumens: '3e3'", "projectors[0].brightness.lumens", "it is quoted", None),
    ("up-zero", "up: [0, 0, 1]", "up: [0, 0, 0]", "projectors[0].pose.up", "zero length", (20, 7)),
    ("up-parallel", "up: [0, 0, 1]", "up: [0, -1, 0]", "projectors[0].pose.up", "parallel to the view direction", (20, 7)),
    ("up-antiparallel", "up: [0, 0, 1]", "up: [0, 3, 0]", "projectors[0].pose.up", "parallel to the view direction", None),
    ("plane-up-not-perpendicular", DOME,
     "  - {type: plane, name: w, center: [0, 1, 1], normal: [0, -1, 0], up: [0, 0.5, 1], size_m: [2, 2]}\n",
     "surfaces[0].up", "not perpendicular to normal", (4, 67)),
    ("plane-up-zero", DOME, "  - {type: plane, name: w, center: [0, 1, 1], normal: [0, -1, 0], up: [0, 0, 0], size_m: [2, 2]}\n",
     "surfaces[0].up", "zero length", None),
    ("plane-normal-zero", DOME, "  - {type: plane, name: w, center: [0, 1, 1], normal: [0, 0, 0], size_m: [2, 2]}\n",
     "surfaces[0].normal", "zero length", None),
    ("mirror-cap-axis-zero", "axis: [0, 1, 0]", "axis: [0, 0, 0]", "mirrors[0].cap.axis", "zero length", None),
    ("look-at-is-position", "look_at: [0, -2, 0.4]", "look_at: [0, -0.9, 0.4]", "projectors[0].pose.look_at",
     "look_at equals position", (19, 7)),
    ("pose-no-orientation", POSE, "      position: [0, -0.9, 0.4]\n", "projectors[0].pose", "no orientation", (17, 5)),
    ("pose-two-forms", "      up: [0, 0, 1]\n", "      up: [0, 0, 1]\n      yaw_deg: 10\n", "projectors[0].pose.yaw_deg",
     "cannot be combined with look_at", None),
    ("pose-no-position", "      position: [0, -0.9, 0.4]\n", "", "projectors[0].pose.position", "missing required key 'position'", None),
    ("pose-shear-matrix", POSE, "      world_from_projector: [[1,0,0,0],[0,1,0.2,0],[0,0,1,0],[0,0,0,1]]\n",
     "projectors[0].pose.world_from_projector", "not orthonormal", (18, 7)),
    ("pose-reflection", POSE, "      world_from_projector: [[-1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n",
     "projectors[0].pose.world_from_projector", "determinant", None),
    ("pose-bad-last-row", POSE, "      world_from_projector: [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,1,1]]\n",
     "projectors[0].pose.world_from_projector", "last row", None),
    ("resolution-zero", "[1920, 1080]", "[0, 1080]", "projectors[0].resolution[0]", "out of range", (16, 18)),
    ("resolution-absurd", "[1920, 1080]", "[1920, 20000]", "projectors[0].resolution[1]", "out of range", None),
    ("resolution-negative", "[1920, 1080]", "[-1920, 1080]", "projectors[0].resolution[0]", "out of range", None),
    ("resolution-fraction", "[1920, 1080]", "[1920.5, 1080]", "projectors[0].resolution[0]", "whole number", None),
    ("resolution-string", "[1920, 1080]", "['1920', 1080]", "projectors[0].resolution[0]", "it is quoted", None),
    ("mesh-absolute", DOME, "  - type: mesh\n    name: m\n    file: /etc/room.obj\n", "surfaces[0].file", "absolute path", (6, 5)),
    ("mesh-dotdot", DOME, "  - type: mesh\n    name: m\n    file: meshes/../../room.obj\n", "surfaces[0].file", "'..'", (6, 5)),
    ("mesh-url", DOME, "  - type: mesh\n    name: m\n    file: https://example.com/room.obj\n", "surfaces[0].file", "URL scheme", None),
    ("mesh-file-url", DOME, "  - type: mesh\n    name: m\n    file: file:room.obj\n", "surfaces[0].file", "URL scheme", None),
    ("mesh-drive", DOME, "  - type: mesh\n    name: m\n    file: C:/meshes/room.obj\n", "surfaces[0].file", "drive letter", None),
    ("mesh-backslash", DOME, "  - type: mesh\n    name: m\n    file: meshes\\\\room.obj\n", "surfaces[0].file", "backslash", None),
    ("mesh-missing", DOME, "  - type: mesh\n    name: m\n    file: meshes/nothing.obj\n", "surfaces[0].file", "not found", (6, 5)),
    ("mesh-suffix", DOME, "  - type: mesh\n    name: m\n    file: meshes/room.dae\n", "surfaces[0].file", "not a supported mesh file", None),
    ("mirror-reference", "    mirror: mirror\n", "    mirror: miror\n", "projectors[0].mirror", "did you mean 'mirror'?", (24, 5)),
    ("effect-unknown", "effects: [mirror,", "effects: [mirrors,", "effects[0]", "did you mean 'mirror'?", None),
    ("duplicate-key", "    radius_m: 2.5\n", "    radius_m: 2.5\n    radius_m: 3\n", "surfaces[0].radius_m", "duplicate key", (8, 5)),
    ("python-tag", "radius_m: 2.5", "radius_m: !!python/object/apply:os.system [ls]", "surfaces[0].radius_m", "not allowed", None),
    ("custom-tag", "radius_m: 2.5", "radius_m: !metres 2.5", "surfaces[0].radius_m", "not allowed", None),
]


@pytest.mark.parametrize("venue", VENUES, ids=[v.stem for v in VENUES])
def test_example_venues_validate(run_cli, venue):
    code, out, err = run_cli("validate", venue)
    assert code == 0, err
    assert err == ""
    assert out.startswith(f"{venue}: OK")


def test_all_five_example_venues_exist():
    assert {v.stem for v in VENUES} >= {"mirror-dome", "fisheye-dome", "room-mapping", "panorama", "cave"}


def test_validate_defaults_to_mirror_dome(run_cli):
    code, out, _ = run_cli("validate")
    assert code == 0
    assert "mirror-dome.yaml: OK" in out


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input(mutate, validate_fails, case):
    _, old, new, path, fragment, where = case
    got = validate_fails(mutate(old, new))
    assert got["path"] == path, got["text"]
    assert fragment in got["msg"], got["text"]
    if where is not None:
        assert (got["line"], got["col"]) == where, got["text"]


def test_unknown_key_lists_allowed_keys(mutate, validate_fails):
    got = validate_fails(mutate("radius_m: 2.5", "radius: 2.5"))
    assert got["msg"].endswith("(allowed: type, name, center, radius_m, tilt_deg, elevation_deg, segments)")


def test_alias_bomb(write_venue, validate_fails):
    rows = ["a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for i, name in enumerate("bcdefghi"):
        prev = "abcdefghi"[i]
        rows.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 10) + "]")
    got = validate_fails(write_venue("\n".join(rows) + "\n"))  # 10^9 nodes if expanded
    assert "alias bomb" in got["msg"]


def test_recursive_alias(write_venue, validate_fails):
    got = validate_fails(write_venue("version: 1\nloop: &x [*x]\n"))
    assert "recursive alias" in got["msg"]


def test_oversize_venue_file(write_venue, validate_fails, monkeypatch):
    import toolkit.venue.loader as loader

    def never(*a, **k):
        raise AssertionError("an oversize file must be refused before parsing")

    monkeypatch.setattr(loader, "_compose_yaml", never)
    big = "# " + "x" * (loader.MAX_VENUE_BYTES + 10) + "\n"
    got = validate_fails(write_venue(big))
    assert f"over the cap of {loader.MAX_VENUE_BYTES}" in got["msg"]


def test_missing_venue_file(tmp_path, validate_fails):
    got = validate_fails(tmp_path / "nope.yaml")
    assert "not found" in got["msg"]


def test_unknown_venue_suffix(write_venue, validate_fails, base_text):
    got = validate_fails(write_venue(base_text, "venue.txt"))
    assert "unknown venue file type" in got["msg"] and ".yaml" in got["msg"]


def test_empty_venue_file(write_venue, validate_fails):
    assert "empty" in validate_fails(write_venue(""))["msg"]


def _mesh_venue(mutate, file: str):
    return mutate(DOME, f"  - type: mesh\n    name: m\n    file: {file}\n")


def test_mesh_symlink_escape(tmp_path, mutate, validate_fails):
    outside = tmp_path.parent / f"{tmp_path.name}-outside"
    outside.mkdir()
    (outside / "room.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    os.symlink(outside, tmp_path / "meshes")
    got = validate_fails(_mesh_venue(mutate, "meshes/room.obj"))
    assert got["path"] == "surfaces[0].file"
    assert "outside the venue folder" in got["msg"]


def test_mesh_empty(tmp_path, mutate, validate_fails):
    (tmp_path / "room.obj").write_bytes(b"")
    got = validate_fails(_mesh_venue(mutate, "room.obj"))
    assert (got["path"], got["line"]) == ("surfaces[0].file", 6)
    assert "empty" in got["msg"]


def test_mesh_without_faces(tmp_path, mutate, validate_fails):
    (tmp_path / "room.obj").write_text("# only vertices\nv 0 0 0\nv 1 0 0\n")
    assert "no faces" in validate_fails(_mesh_venue(mutate, "room.obj"))["msg"]


def test_mesh_malformed_ply(tmp_path, mutate, validate_fails):
    (tmp_path / "room.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                                        b"property float y\nproperty float z\nelement face 1\n"
                                        b"property list uchar int vertex_indices\nend_header\n\x00\x01")
    got = validate_fails(_mesh_venue(mutate, "room.ply"))
    assert got["path"] == "surfaces[0].file"
    assert "could not be read" in got["msg"] or "no triangles" in got["msg"], got["text"]


def test_mesh_malformed_stl(tmp_path, mutate, validate_fails):
    (tmp_path / "room.stl").write_bytes(b"\x00" * 80 + struct.pack("<I", 5) + b"\x00" * 10)
    assert "neither a binary STL" in validate_fails(_mesh_venue(mutate, "room.stl"))["msg"]


def test_mesh_oversized(tmp_path, mutate, validate_fails, monkeypatch):
    import toolkit.venue.meshfiles as mf

    monkeypatch.setattr(mf, "MAX_MESH_BYTES", 64)
    (tmp_path / "room.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n" + "f 1 2 3\n" * 20)
    got = validate_fails(_mesh_venue(mutate, "room.obj"))
    assert "over the cap of 64 bytes" in got["msg"]


def test_mesh_face_budget_checked_before_loading(tmp_path, mutate, validate_fails, monkeypatch):
    import trimesh

    import toolkit.venue.meshfiles as mf

    monkeypatch.setattr(mf, "MAX_MESH_FACES", 10)

    def never(*a, **k):
        raise AssertionError("the face budget must be checked before trimesh parses the file")

    monkeypatch.setattr(trimesh, "load", never)
    (tmp_path / "room.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n" + "f 1 2 3\n" * 11)
    got = validate_fails(_mesh_venue(mutate, "room.obj"))
    assert "11 faces, over the budget of 10" in got["msg"]


def test_mesh_binary_stl_budget_from_header(tmp_path, mutate, validate_fails, monkeypatch):
    import toolkit.venue.meshfiles as mf

    monkeypatch.setattr(mf, "MAX_MESH_FACES", 2)
    tri = struct.pack("<12fH", *([0.0] * 3 + [0, 0, 0, 1, 0, 0, 0, 1, 0]), 0)
    (tmp_path / "room.stl").write_bytes(b"\x00" * 80 + struct.pack("<I", 3) + tri * 3)
    assert "3 faces, over the budget of 2" in validate_fails(_mesh_venue(mutate, "room.stl"))["msg"]


def test_mesh_valid_obj(tmp_path, mutate, run_cli):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "room.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    code, out, err = run_cli("validate", _mesh_venue(mutate, "meshes/room.obj"))
    assert (code, err) == (0, ""), err


def test_glb_with_external_buffer(tmp_path, mutate, validate_fails):
    import json

    doc = json.dumps({"asset": {"version": "2.0"}, "buffers": [{"uri": "../../secret.bin", "byteLength": 4}]}).encode()
    doc += b" " * (-len(doc) % 4)
    glb = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(doc)) + struct.pack("<II", len(doc), 0x4E4F534A) + doc
    (tmp_path / "m.glb").write_bytes(glb)
    assert "external file" in validate_fails(_mesh_venue(mutate, "m.glb"))["msg"]


def test_1e3_is_a_number(mutate, run_cli):
    code, _, err = run_cli("validate", mutate("lumens: 3000", "lumens: 3e3"))
    assert (code, err) == (0, "")


def test_validate_several_files_stops_at_first_bad(run_cli, mutate):
    bad = mutate("radius_m: 2.5", "radius_m: -1")
    code, out, err = run_cli("validate", VENUES[0], bad, VENUES[1])
    assert code == 2
    assert out.count(": OK") == 1
    assert err.count("\n") == 1 and "surfaces[0].radius_m: -1 is out of range (allowed: a value > 0)" in err


def test_mesh_symlink_loop(tmp_path, mutate, validate_fails):
    os.symlink(tmp_path / "loop.obj", tmp_path / "loop.obj")
    got = validate_fails(_mesh_venue(mutate, "loop.obj"))
    assert got["path"] == "surfaces[0].file"
