"""08: render a 3D scene straight into a 180-degree domemaster with the visual-sphere rasterizer.

No cube map and no resampling: every pixel's direction comes from the map, every edge is a
half-space test on the unit sphere with an anti-aliased pixel step.
"""

import os
import tempfile
from pathlib import Path

import numpy as np

from toolkit.gl import gl_context, renderer_string
from toolkit.io import write_image
from toolkit.projection import perspective_map
from toolkit.raster import Rasterizer, load_scene

out = Path(os.environ.get("VSTK_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="vstk-example-"))
dirs, valid = perspective_map("fisheye:fov=180", (384, 384))
# look up: the map's +Z (forward) is the world's +Z (zenith), picture-down is world +Y
scene = load_scene("builtin:demo")
eye = np.array([0.0, 0.0, 1.2])
with gl_context() as ctx:
    with Rasterizer(ctx, dirs, valid) as rast:
        frame = rast.render(scene, eye, step="pstep", hsr="depth")
    print("GL renderer:", renderer_string(ctx))
write_image(out / "domemaster.png", np.clip(frame.color, 0, 1) ** (1 / 2.2))
print(f"coverage {frame.coverage[valid].mean():.1%}, timings {({k: round(v, 1) for k, v in frame.timings_ms.items()})}")
print(f"wrote {out / 'domemaster.png'}")
