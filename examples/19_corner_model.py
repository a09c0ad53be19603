"""19: a triangle's coverage at its corners: the corner model against (1b)'s minimum of the edge ramps.

A soup of small triangles (2-4 pixels) in a 256x256 fisheye, rendered by the float64 reference with
``corners="overlap"`` (the default) and ``corners="min"``, against the hard tests (bstep) on a 4x4
sub-pixel map, box-filtered. ``Rasterizer.render`` and ``vstk raster --corners`` take the same choice.
"""

import numpy as np

from toolkit.projection import perspective_map
from toolkit.raster import Mesh, Scene, rasterize_reference
from toolkit.raster.map_input import supersampled_map
from toolkit.raster.result import box_resolve

size, n_sub = (256, 256), 4
dirs, valid = perspective_map("fisheye:fov=180", size)
rng = np.random.default_rng(19)
# 400 small triangles 3 m in front of the eye (+Z: the map's forward), random shapes and orientations
centres = np.stack([rng.uniform(-2.0, 2.0, 400), rng.uniform(-2.0, 2.0, 400), np.full(400, 3.0)], axis=1)
vertices = (centres[:, None, :] + rng.normal(scale=0.1, size=(400, 3, 3)) * [1.0, 1.0, 0.0]).reshape(-1, 3)
scene = Scene(meshes=[Mesh(vertices, np.arange(1200).reshape(400, 3))])
eye = np.zeros(3)

sub_dirs, sub_valid = supersampled_map(dirs, valid, n_sub)
truth = box_resolve(rasterize_reference(scene, sub_dirs, sub_valid, eye, step="bstep", hsr="sum"), sub_valid, n_sub)
edge = valid & (truth.coverage > 0) & (truth.coverage < 1)
for model in ("min", "overlap"):
    cov = rasterize_reference(scene, dirs, valid, eye, step="pstep", hsr="sum", corners=model).coverage
    print(f"corners={model:8s} mean edge coverage error {np.abs(cov - truth.coverage)[edge].mean():.4f} "
          f"over {int(edge.sum())} edge pixels")
