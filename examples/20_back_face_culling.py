"""20: back faces that no ray reaches: ``cull_back="auto"`` (the default) against two-sided drawing.

Five closed icospheres and one open bowl around the eye, in a 128x96 fisheye, through the float64
reference. "auto" culls the spheres' back faces (the eye is outside each of them: every ray enters a
sphere through a front face first) and keeps the bowl two-sided (it is open: its inside shows). The
pixels a front face covers wholly are the same; the silhouettes are compared with the hard tests
(bstep) on 4x4 sub-pixels, box-filtered.
With the eye inside a sphere, that sphere's back faces are what it sees, and "auto" keeps them.
``Rasterizer.render(cull_back=...)`` and ``vstk raster --cull auto|back|none`` take the same choice.
"""

import numpy as np
import trimesh

from toolkit.projection import perspective_map
from toolkit.raster import Mesh, Scene, rasterize_reference
from toolkit.raster.map_input import supersampled_map
from toolkit.raster.primitives import build_primitives
from toolkit.raster.topology import auto_cull

size, n_sub = (128, 96), 4
dirs, valid = perspective_map("fisheye:fov=180", size)
spheres = [trimesh.creation.icosphere(subdivisions=2, radius=0.5) for _ in range(5)]
for k, (s, a) in enumerate(zip(spheres, np.linspace(-1.0, 1.0, 5))):  # +Z is the map's forward
    s.apply_translation((2.0 * np.sin(a), 0.3 * np.cos(3 * a), 2.0 * np.cos(a)))
field = trimesh.util.concatenate(spheres)
bowl = trimesh.creation.icosphere(subdivisions=2, radius=0.6)
bowl.apply_translation((0.0, 0.9, 2.6))
bowl.update_faces(bowl.triangles_center[:, 1] > 0.75)  # the top cut off: open
scene = Scene(meshes=[Mesh(field.vertices, field.faces), Mesh(bowl.vertices, bowl.faces)])
eye = np.zeros(3)

for cull in (False, "auto"):
    print(f"cull_back={cull!s:5s} primitives drawn: {len(build_primitives(scene, eye, cull_back=cull))}")
frames = {c: rasterize_reference(scene, dirs, valid, eye, step="gpstep", cull_back=c) for c in (False, "auto")}
full = (frames[False].coverage >= 1) & (frames["auto"].coverage >= 1)
same = np.array_equal(frames[False].color[full], frames["auto"].color[full])
print(f"{int(full.sum())} wholly covered pixels, identical: {same}")

sub_dirs, sub_valid = supersampled_map(dirs, valid, n_sub)
V = np.concatenate([field.vertices, bowl.vertices])
F = np.concatenate([field.faces, bowl.faces + len(field.vertices)])
truth = rasterize_reference(Scene(meshes=[Mesh(V, F)]), sub_dirs, sub_valid, eye, step="bstep", cull_back=False)
cov = truth.coverage.reshape(size[1], n_sub, size[0], n_sub).mean(axis=(1, 3))
edge = valid & (cov > 0) & (cov < 1)
for c, f in frames.items():
    print(f"cull_back={c!s:5s} mean silhouette coverage error {np.abs(f.coverage - cov)[edge].mean():.4f} "
          f"({int(edge.sum())} pixels, against the hard tests on {n_sub}x{n_sub} sub-pixels)")
inside = field.vertices[:len(spheres[0].vertices)].mean(axis=0)
m = auto_cull(field.faces, field.vertices, inside)
print(f"the eye inside the first sphere: {int((~m).sum())} of its {len(spheres[0].faces)} faces kept two-sided")
