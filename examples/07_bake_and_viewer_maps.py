"""07: bake the default venue (mirror dome) and derive the viewer-dependent maps for two eye positions.

The bake is cached: the second call reuses it; only the maps change with the viewer.
"""

import os
import tempfile
from pathlib import Path

from toolkit.bake.cache import bake_venue
from toolkit.maps.compute import compute_maps
from toolkit.venue import DEFAULT_VENUE, load_venue
from toolkit.venue.resize import scaled_venue

out = Path(os.environ.get("VSTK_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="vstk-example-"))
venue = scaled_venue(load_venue(DEFAULT_VENUE), 0.25)  # a quarter of the projector's resolution
bakes = bake_venue(venue, out / "bake")
for entry in bakes.projectors:
    s = entry.bake.stats()
    print(f"{entry.name}: {entry.bake.resolution[0]}x{entry.bake.resolution[1]}, stats {s}")
again = bake_venue(venue, out / "bake")
print("second bake reused the cache:", all(e.cached for e in again.projectors))
for eye in ([0.0, 0.5, 1.2], [0.5, 0.0, 1.0]):
    maps = compute_maps(venue, again, eye)
    pm = maps.projectors[0]
    print(f"eye {eye}: {pm.valid.mean():.1%} of pixels mapped, brightness range "
          f"{pm.brightness[pm.valid].min():.3f}-{pm.brightness[pm.valid].max():.3f}, skipped: {maps.skipped}")
