"""Fixtures for the venue tests: a small valid venue as text, and writers for its variants."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

BASE = (Path(__file__).with_name("base_venue.yaml")).read_text(encoding="utf-8")  # line numbers matter to the tests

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
