"""Make ``tests/tolerances.py`` importable; ``small_venue`` writes a shrunken copy of an example venue."""

import copy
import json
import shutil
import sys
from pathlib import Path

import pytest

_TESTS = Path(__file__).resolve().parents[1]
if str(_TESTS) not in sys.path:
    sys.path.insert(0, str(_TESTS))
VENUES = _TESTS.parent / "venues"


def venue_dict(name: str) -> dict:
    from ruamel.yaml import YAML

    return YAML(typ="safe").load((VENUES / f"{name}.yaml").read_text())


@pytest.fixture
def small_venue(tmp_path):
    """``small_venue(name, size=(160, 90), edit=None, file=None)`` -> (Venue, path).

    Copies ``venues/<name>.yaml`` as JSON into ``tmp_path`` (with its meshes), every projector at
    ``size``; ``edit(dict)`` may change the dict first.
    """
    from toolkit.venue import load_venue

    def make(name, size=(160, 90), edit=None, file=None):
        d = copy.deepcopy(venue_dict(name))
        for p in d["projectors"]:
            p["resolution"] = list(size)
        if edit is not None:
            edit(d)
        if (VENUES / "meshes").is_dir() and not (tmp_path / "meshes").exists():
            shutil.copytree(VENUES / "meshes", tmp_path / "meshes")
        path = tmp_path / (file or f"{name}.json")
        path.write_text(json.dumps(d))
        return load_venue(path), path

    return make
