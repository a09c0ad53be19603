"""The safe YAML/JSON reader: scalars (YAML 1.2 core), positions, aliases, JSON."""

from __future__ import annotations

import json

import pytest

from toolkit.venue import VenueError, load_venue
from toolkit.venue.loader import read_document


def test_scalars_follow_yaml_1_2(write_venue):
    doc = read_document(write_venue("a: 1e3\nb: 1.5E-2\nc: yes\nd: no\ne: on\nf: '1e3'\ng: 0x10\nh: 010\ni: null\nj: true\n"))
    d = doc.data
    assert d["a"] == 1000.0 and isinstance(d["a"], float)
    assert d["b"] == pytest.approx(0.015)
    assert (d["c"], d["d"], d["e"]) == ("yes", "no", "on")  # not booleans (YAML 1.1's "Norway problem")
    assert d["f"] == "1e3"
    assert (d["g"], d["h"]) == (16, 10)
    assert d["i"] is None and d["j"] is True


def test_more_yaml_1_2_scalars(write_venue):
    d = read_document(write_venue("a: [.5, 5., +1, -0, 0b101, 1.5e+3, 1E3, .Inf, -.INF, TRUE, False, Yes, ~, 12:30]\n")).data
    assert d["a"][:9] == [0.5, 5.0, 1, 0, 5, 1500.0, 1000.0, float("inf"), float("-inf")]
    assert d["a"][9:] == [True, False, "Yes", None, "12:30"]


def test_locations_are_one_based_key_positions(write_venue, base_text):
    doc = read_document(write_venue(base_text))
    assert doc.locations[("projectors", 0, "pose", "up")] == (20, 7)
    assert doc.locations[("surfaces", 0, "center", 2)] == (6, 20)
    assert doc.locate(("projectors", 0, "pose", "nonexistent")) == (17, 5)


def test_merge_keys(write_venue, base_text):
    text = base_text.replace("    brightness: {lumens: 3000}\n", "    brightness:\n      <<: &b {lumens: 2000, gamma: 2.4}\n      gamma: 2.0\n")
    v = load_venue(write_venue(text))
    assert v.projectors[0].brightness.lumens == 2000.0
    assert v.projectors[0].brightness.gamma == 2.0  # explicit keys win over merged ones


def test_anchors_and_aliases_expand(write_venue, base_text):
    text = base_text.replace("center: [0, 0, 0]", "center: &c [0, 0, 0.5]").replace("position: [0, 0, 1.2]", "position: *c")
    v = load_venue(write_venue(text))
    assert v.viewer.position == (0.0, 0.0, 0.5)


def test_json_venue_loads_with_positions(write_venue, base_text):
    data = read_document(write_venue(base_text)).data
    text = json.dumps(data, indent=2)
    v = load_venue(write_venue(text, "v.json"))
    assert v.projectors[0].resolution == (1920, 1080)
    data["surfaces"][0]["radius"] = data["surfaces"][0].pop("radius_m")
    text = json.dumps(data, indent=2)
    p = write_venue(text, "bad.json")
    with pytest.raises(VenueError) as exc:
        load_venue(p)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if '"radius"' in t)
    assert exc.value.line == line
    assert exc.value.path == ("surfaces", 0, "radius")
    assert "did you mean 'radius_m'?" in str(exc.value)


@pytest.mark.parametrize("text, fragment, line", [
    ('{"version": 1,\n "name": }', "JSON syntax error", 2),
    ('{"version": NaN}', "not a number JSON allows", None),
    ('{"version": Infinity}', "not a number JSON allows", None),
    ('{"a": 1, "a": 2}', "duplicate key", None),
])
def test_json_errors(write_venue, text, fragment, line):
    with pytest.raises(VenueError) as exc:
        load_venue(write_venue(text, "v.json"))
    assert fragment in str(exc.value)
    if line is not None:
        assert exc.value.line == line


def test_non_utf8(tmp_path):
    p = tmp_path / "v.yaml"
    p.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(VenueError, match="not UTF-8"):
        load_venue(p)


def test_top_level_must_be_mapping(write_venue):
    with pytest.raises(VenueError, match="top level must be a mapping"):
        load_venue(write_venue("- 1\n- 2\n"))


def test_multiple_documents_rejected(write_venue, base_text):
    with pytest.raises(VenueError, match="YAML syntax error"):
        load_venue(write_venue(base_text + "---\nversion: 1\n"))


def test_non_string_keys_rejected(write_venue):
    with pytest.raises(VenueError, match="keys must be plain strings"):
        load_venue(write_venue("1: a\n"))


def test_deep_nesting_rejected(write_venue):
    with pytest.raises(VenueError, match="nested"):
        load_venue(write_venue("a: " + "[" * 200 + "]" * 200 + "\n"))


def test_venue_error_is_an_input_error():
    from toolkit.errors import InputError

    e = VenueError("bad", file="f.yaml", line=3, col=4, path=("a", 0, "b"), allowed=["x", "y"])
    assert isinstance(e, InputError)
    assert str(e) == "f.yaml:3:4: a[0].b: bad (allowed: x, y)"


def test_node_budget_stops_the_parser(write_venue, monkeypatch):
    import toolkit.venue.loader as loader

    monkeypatch.setattr(loader, "MAX_YAML_NODES", 100)
    with pytest.raises(VenueError, match="more than 100 YAML nodes") as exc:
        load_venue(write_venue("a:\n" + "".join(f"- {i}\n" for i in range(200))))
    assert exc.value.line == 99  # node 101 (map, key, list, items...) is item 97 on line 99, not the end of the file
    with pytest.raises(VenueError, match="more than 100 YAML nodes"):
        load_venue(write_venue(json.dumps({"a": list(range(200))}), "v.json"))


def test_nesting_budget(write_venue):
    text = "".join("  " * i + f"k{i}:\n" for i in range(100))
    with pytest.raises(VenueError, match="nested deeper than 64 levels") as exc:
        load_venue(write_venue(text))
    assert exc.value.line == 64


def test_lone_surrogate_escape_rejected(write_venue):
    with pytest.raises(VenueError, match="unpaired surrogate"):
        load_venue(write_venue('version: 1\nname: "\\ud800"\n'))


def test_json_surrogate_pairs_are_read_by_json(write_venue, base_text):
    data = read_document(write_venue(base_text)).data
    data["description"] = "dome \U00010000"
    v = load_venue(write_venue(json.dumps(data), "v.json"))  # json.dumps writes a \\ud800\\udc00 pair
    assert v.description == "dome \U00010000"


def test_absurd_numbers_rejected(write_venue, base_text):
    with pytest.raises(VenueError, match=r"absurdly large \(allowed: numbers with \|x\| <= 1e\+06\)"):
        load_venue(write_venue(base_text.replace("radius_m: 2.5", "radius_m: 1e300")))


def test_json_lone_surrogate_rejected(write_venue):
    with pytest.raises(VenueError, match="unpaired surrogate"):
        load_venue(write_venue('{"version": 1, "name": "\\ud800"}', "v.json"))
