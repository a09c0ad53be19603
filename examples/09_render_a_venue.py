"""09: one compensated frame per projector for a viewer position (what `vstk render` does).

Room mapping: three overlapping projectors on a room mesh; brightness and blend weights applied.
"""

import os
import tempfile
from pathlib import Path

from toolkit.runtime import render_venue
from toolkit.venue import DEFAULT_VENUE

out = Path(os.environ.get("VSTK_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="vstk-example-"))
venue = Path(DEFAULT_VENUE).parent / "room-mapping.yaml"
written, frames = render_venue(venue, out / "room", eye=[0.0, 0.0, 1.6], scale=0.1)
for f in frames:
    print(f"{f.name}: {f.signal.shape[1]}x{f.signal.shape[0]}, content on {(f.coverage > 0).mean():.1%}")
print(f"wrote {len(written)} files under {out / 'room'}")
