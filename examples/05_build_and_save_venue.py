"""05: build a venue in Python, validate it, save it as YAML and load it back.

Validation errors from Python name the key path too (pydantic's ValidationError); files get the
one-line ``FILE:LINE:COL: key.path: ...`` messages of ``load_venue``.
"""

import os
import tempfile
from pathlib import Path

from toolkit.venue import Venue, load_venue
from toolkit.venue.writer import save_venue

venue = Venue.model_validate({
    "version": 1,
    "name": "one-wall",
    "surfaces": [{"type": "plane", "name": "wall", "center": [0, 3, 1.5], "normal": [0, -1, 0],
                  "up": [0, 0, 1], "size_m": [4, 2.25]}],
    "projectors": [{"name": "p", "resolution": [1920, 1080],
                    "pose": {"position": [0, -3, 1.5], "look_at": [0, 3, 1.5]},
                    "lens": {"type": "pinhole", "throw_ratio": 1.5}}],
    "effects": ["inverse_square", "incidence"],
})
with tempfile.TemporaryDirectory(prefix="vstk-example-") as tmp:
    out_dir = Path(os.environ.get("VSTK_EXAMPLE_OUT") or tmp)
    path = save_venue(venue, out_dir / "one-wall.yaml")
    print(f"wrote {path}:")
    print(path.read_text())
    again = load_venue(path)
assert again.model_dump() == venue.model_dump()
p = again.projectors[0]
print("picture width on the wall:", 6.0 / p.lens.throw_ratio_for(p.resolution), "m")
