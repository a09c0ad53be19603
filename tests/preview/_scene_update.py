"""Run by tests/preview/test_watch.py in a subprocess (a VTK EGL window stays out of the test process).

argv: venue file. Prints one JSON line: how far the shots of a Scene3D updated in place from one
preview to the next (built in between, as --watch does) lie from the shots of a Scene3D built for the next preview, and how different
the views are from each other (the shots must not all be the same picture).
"""

import json
import sys
from pathlib import Path

import numpy as np

from toolkit.gl import gl_context
from toolkit.preview.pipeline import build_preview
from toolkit.preview.scene3d import Scene3D
from toolkit.venue import load_venue

venue = load_venue(Path(sys.argv[1]))
_cm = gl_context()
ctx = _cm.__enter__()  # one kept context for every build, as --watch keeps it
kw = dict(scale=1.0, view_size=(48, 48), surface_vertices=3000, ctx=ctx)
first = build_preview(venue, **kw)
p = venue.projectors[0]
pose = p.pose.model_copy(update={"position": tuple(np.asarray(p.position) + [0.15, 0.0, 0.05])})
moved = venue.model_copy(update={"projectors": [p.model_copy(update={"pose": pose})] + list(venue.projectors[1:])})
views = [("light", "overview"), ("light", "viewer"), ("px_per_m", "overview"), ("incidence_deg", "overview")]


def shots(sc):
    return [sc.shot(layer, cam, rays=layer == "light").astype(np.float64) for layer, cam in views]


sc = Scene3D(first, window_size=(240, 180))
before = shots(sc)
second = build_preview(moved, **kw)  # GL work (bake, raster) between the shots, as under --watch
ok = sc.update(second)
updated = shots(sc)
sc.close()
sc = Scene3D(second, window_size=(240, 180))
fresh = shots(sc)
sc.close()
print("RESULT " + json.dumps({
    "updated": ok,
    "updated_vs_fresh": max(float(np.abs(a - b).mean()) for a, b in zip(updated, fresh)),
    "before_vs_fresh": min(float(np.abs(a - b).mean()) for a, b in zip(before, fresh)),
    "between_views": min(float(np.abs(fresh[i] - fresh[j]).mean()) for i in range(4) for j in range(i + 1, 4)),
}))
