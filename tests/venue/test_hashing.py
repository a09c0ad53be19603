"""Bake-cache hashes: stable under formatting, sensitive to exactly the parts they cover."""

from __future__ import annotations

from toolkit.venue import load_venue
from toolkit.venue.hashing import venue_hash_parts

MESH_DOME = "  - type: dome\n    name: dome\n    center: [0, 0, 0]\n    radius_m: 2.5\n"


def _h(write_venue, text, name="venue.yaml"):
    return venue_hash_parts(load_venue(write_venue(text, name)))


def test_shape_and_hex(write_venue, base_text):
    h = _h(write_venue, base_text)
    assert set(h) == {"projectors", "surfaces", "mirrors", "viewer", "content", "effects"}
    assert set(h["projectors"]) == {"proj"}
    for v in [h["projectors"]["proj"], h["surfaces"], h["mirrors"], h["viewer"], h["content"], h["effects"]]:
        assert len(v) == 64 and int(v, 16) >= 0


def test_formatting_does_not_change_hashes(write_venue, base_text):
    a = _h(write_venue, base_text)
    text = ("# a comment\n" + base_text.replace("radius_m: 2.5", "radius_m: 2.50")
            .replace("resolution: [1920, 1080]", "resolution: [1920.0, 1080]")
            .replace("      up: [0, 0, 1]\n", "      up: [0, 0, 1]\n      roll_deg: 0\n")
            .replace("effects: [mirror, inverse_square]", "effects: [inverse_square, mirror, mirror]"))
    assert _h(write_venue, text, "b.yaml") == a


def test_each_part_changes_only_its_hash(write_venue, base_text):
    a = _h(write_venue, base_text)
    changes = {
        "surfaces": base_text.replace("radius_m: 2.5", "radius_m: 2.6"),
        "viewer": base_text.replace("position: [0, 0, 1.2]", "position: [0, 0, 1.3]"),
        "effects": base_text.replace("effects: [mirror, inverse_square]", "effects: [mirror]"),
        "content": base_text + "content: {scene: builtin:other}\n",
    }
    for part, text in changes.items():
        b = _h(write_venue, text, f"{part}.yaml")
        for key in a:
            assert (a[key] != b[key]) == (key == part), (part, key)


def test_projector_hash_covers_pose_lens_resolution_and_its_mirror(write_venue, base_text):
    a = _h(write_venue, base_text)["projectors"]["proj"]
    for old, new in [("look_at: [0, -2, 0.4]", "look_at: [0, -2, 0.5]"), ("throw_ratio: 1.8", "throw_ratio: 1.7"),
                     ("[1920, 1080]", "[1280, 720]"), ("radius_m: 0.25", "radius_m: 0.3")]:
        assert _h(write_venue, base_text.replace(old, new), "x.yaml")["projectors"]["proj"] != a, new
    # brightness and names are not bake inputs
    same = base_text.replace("lumens: 3000", "lumens: 5000").replace("name: proj", "name: p2")
    assert _h(write_venue, same, "y.yaml")["projectors"]["p2"] == a


def test_mesh_bytes_are_hashed(tmp_path, write_venue, base_text):
    text = base_text.replace(MESH_DOME, "  - type: mesh\n    name: room\n    file: room.obj\n")
    (tmp_path / "room.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    a = _h(write_venue, text)
    (tmp_path / "room.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 2 0\nf 1 2 3\n")
    b = _h(write_venue, text)
    assert a["surfaces"] != b["surfaces"]
    assert a["projectors"] == b["projectors"] and a["mirrors"] == b["mirrors"]


def test_missing_mesh_is_an_input_error(tmp_path, monkeypatch):
    import pytest

    from toolkit.errors import InputError
    from toolkit.venue import Venue

    monkeypatch.chdir(tmp_path)
    v = Venue.model_validate({
        "version": 1, "name": "x", "surfaces": [{"type": "mesh", "name": "m", "file": "gone.obj"}],
        "projectors": [{"name": "p", "resolution": [64, 64], "pose": {"position": [0, 0, 0], "yaw_deg": 0},
                        "lens": {"type": "pinhole", "throw_ratio": 1}}]})
    with pytest.raises(InputError, match="gone.obj"):
        venue_hash_parts(v)
