"""Write a venue back to a file (YAML or JSON), atomically; it loads back to an equal venue."""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

from toolkit.errors import InputError


def venue_text(venue, fmt: str = "yaml") -> str:
    """The venue as YAML (leaf lists in flow style) or JSON text; defaults are left out."""
    data = venue.to_dict()
    if fmt == "json":
        return json.dumps(data, indent=2) + "\n"
    if fmt != "yaml":
        raise InputError(f"venue format {fmt!r} (allowed: yaml, json)")
    from ruamel.yaml import YAML

    yaml = YAML(typ="safe", pure=True)
    yaml.default_flow_style = None  # innermost lists and mappings inline: center: [0.0, 0.0, 1.0]
    yaml.sort_base_mapping_type_on_output = False
    yaml.width = 4096  # keep long descriptions on one line
    buf = io.StringIO()
    yaml.dump(data, buf)
    return buf.getvalue()


def save_venue(venue, path: str | os.PathLike) -> Path:
    """Write ``venue`` to ``path`` (``.yaml``/``.yml`` or ``.json``, chosen by the suffix); return the path.

    Relative mesh and scene paths are written as they are: save next to the files they name.
    """
    from toolkit.io.atomic import atomic_write_text

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".yaml", ".yml", ".json"):
        raise InputError(f"{path}: unknown venue file type {path.suffix!r} (allowed: .yaml, .yml, .json)")
    atomic_write_text(path, venue_text(venue, "json" if suffix == ".json" else "yaml"))
    return path
