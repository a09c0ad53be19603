"""06: perspective maps: unit view directions per pixel, for any model, numpy (float64) and GL (float32).

Writes a fisheye map as EXR (R, G, B = direction, A = validity) and its colour picture (v + 1) / 2.
"""

import os
import tempfile
from pathlib import Path

import numpy as np

from toolkit.gl import gl_context
from toolkit.io import write_image
from toolkit.projection import gl_perspective_map, parse_model, perspective_map, write_map

out = Path(os.environ.get("VSTK_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="vstk-example-"))
model = parse_model("universal:fov=200,k=0.2,l=1")
size = (320, 240)
dirs, valid = perspective_map(model, size)
write_map(out / "universal_200.exr", dirs, valid, "universal:fov=200,k=0.2,l=1")
write_image(out / "universal_200.png", np.where(valid[..., None], (dirs + 1) / 2, 0))
# the model's inverse takes the directions back to the pixel centres
st, ok = model.project(dirs[valid], size)
rows, cols = np.nonzero(valid)
centres = np.stack([(cols + 0.5) / size[0], (rows + 0.5) / size[1]], axis=-1)
print(f"valid pixels: {valid.mean():.1%}, round-trip error {np.abs(st[ok] - centres[ok]).max():.1e} (picture units)")
with gl_context() as ctx:
    d_gl, v_gl = gl_perspective_map(ctx, model, size)
both = valid & v_gl
angle = np.arctan2(np.linalg.norm(np.cross(d_gl[both], dirs[both]), axis=-1), np.sum(d_gl[both] * dirs[both], axis=-1))
print(f"GL float32 vs numpy float64: max {angle.max():.2e} rad over {both.sum()} pixels")
print(f"wrote {out / 'universal_200.exr'}")
