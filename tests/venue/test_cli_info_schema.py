"""``vstk info`` and ``vstk schema``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def test_info_text_default(run_cli):
    code, out, err = run_cli("info")
    assert (code, err) == (0, "")
    assert out.startswith("venue mirror-dome")
    for word in ("projectors (1):", "proj: 1920x1080", "via mirror mirror", "surfaces (1):", "dome: dome",
                 "mirrors (1):", "effects:"):
        assert word in out, word


@pytest.mark.parametrize("name, n_proj", [("panorama", 4), ("cave", 4), ("room-mapping", 3), ("fisheye-dome", 1)])
def test_info_json(run_cli, name, n_proj):
    code, out, err = run_cli("info", REPO / "venues" / f"{name}.yaml", "--json")
    assert (code, err) == (0, "")
    s = json.loads(out)
    assert s["name"] == name
    assert len(s["projectors"]) == n_proj
    assert set(s) >= {"projectors", "surfaces", "mirrors", "effects", "viewer"}
    for p in s["projectors"]:
        assert abs(sum(x * x for x in p["forward"]) - 1.0) < 1e-3


def test_info_cave_tracking(run_cli):
    code, out, _ = run_cli("info", REPO / "venues" / "cave.yaml")
    assert code == 0 and "tracked on socket://127.0.0.1:7000" in out


def test_info_bad_venue_one_line(run_cli, tmp_path):
    p = tmp_path / "v.yaml"
    p.write_text("version: 1\nname: x\nsurfacs: []\n")
    code, out, err = run_cli("info", p)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"{p}:3:1: surfacs: unknown key 'surfacs'; did you mean 'surfaces'?")


def test_schema_stdout_and_file(run_cli, tmp_path):
    code, out, _ = run_cli("schema")
    assert code == 0
    schema = json.loads(out)
    assert schema["additionalProperties"] is False
    assert {"surfaces", "projectors", "mirrors", "viewer", "effects"} <= set(schema["properties"])
    dome = schema["$defs"]["DomeSurface"]["properties"]["radius_m"]
    assert dome.get("exclusiveMinimum") == 0 and dome["description"] == "metres"
    assert "-Y" in schema["$defs"]["DomeSurface"]["properties"]["tilt_deg"]["description"]
    assert "OpenCV" in schema["$defs"]["Pose"]["properties"]["world_from_projector"]["description"]
    target = tmp_path / "sub" / "venue.schema.json"
    code, out, _ = run_cli("schema", "-o", target)
    assert code == 0 and str(target) in out
    assert json.loads(target.read_text()) == schema
