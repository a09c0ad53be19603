"""Fixtures for the venue tests: a small valid venue as text, and writers for its variants."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

BASE = """\
version: 1
name: t
surfaces:
  - type: dome
    name: dome
    center: [0, 0, 0]
    radius_m: 2.5
mirrors:
  - type: sphere
    name: mirror
    center: [0, -2, 0.4]
    radius_m: 0.25
    cap: {axis: [0, 1, 0], half_angle_deg: 90}
projectors:
  - name: proj
    resolution: [1920, 1080]
    pose:
      position: [0, -0.9, 0.4]
      look_at: [0, -2, 0.4]
      up: [0, 0, 1]
    lens:
      type: pinhole
      throw_ratio: 1.8
    mirror: mirror
    brightness: {lumens: 3000}
viewer:
  position: [0, 0, 1.2]
effects: [mirror, inverse_square]
"""

LINE_RE = re.compile(r"^(?P<file>[^\n]+?):(?P<line>\d+):(?P<col>\d+): (?P<path>\S+): (?P<msg>.+)$")


@pytest.fixture
def base_text() -> str:
    return BASE


@pytest.fixture
def write_venue(tmp_path):
    """``write_venue(text, name="venue.yaml") -> Path`` in a fresh venue folder."""

    def _write(text: str, name: str = "venue.yaml") -> Path:
        p = tmp_path / name
        p.write_text(text, encoding="utf-8")
        return p

    return _write


@pytest.fixture
def mutate(base_text, write_venue):
    """``mutate(old, new) -> Path``: the base venue with one exact text replacement (must match)."""

    def _mutate(old: str, new: str, name: str = "venue.yaml") -> Path:
        assert old in base_text, old
        return write_venue(base_text.replace(old, new, 1), name)

    return _mutate


@pytest.fixture
def validate_fails(run_cli):
    """Run ``vstk validate PATH``; assert exit 2, one stderr line, no traceback; return the parsed line."""

    def _check(path: Path) -> dict:
        code, out, err = run_cli("validate", path)
        assert code == 2, (code, out, err)
        assert "Traceback" not in err
        lines = err.strip("\n").split("\n")
        assert len(lines) == 1, err
        m = LINE_RE.match(lines[0])
        assert m, lines[0]
        assert m["file"] == str(path)
        d = m.groupdict()
        d["line"], d["col"] = int(d["line"]), int(d["col"])
        d["text"] = lines[0]
        return d

    return _check
