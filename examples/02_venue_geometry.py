"""02: tessellate every surface and mirror of a venue and check which way they face.

Surfaces face the audience (a dome's normals point inwards), mirrors face outwards.
"""

import numpy as np

from toolkit.venue import DEFAULT_VENUE, load_venue
from toolkit.venue.geometry import mirror_mesh, surface_mesh

venue = load_venue(DEFAULT_VENUE)
eye = np.asarray(venue.viewer.position)
for surface in venue.surfaces:
    mesh = surface_mesh(surface, venue.base_dir)
    towards_eye = np.mean(np.sum(mesh.face_normals * (eye - mesh.triangles_center), axis=1) > 0)
    print(f"surface {surface.name}: {len(mesh.faces)} triangles, {mesh.area:.2f} m^2, "
          f"{100 * towards_eye:.0f}% of the faces turned towards the viewer")
for mirror in venue.mirrors:
    mesh = mirror_mesh(mirror, venue.base_dir)
    print(f"mirror {mirror.name}: {len(mesh.faces)} triangles, {mesh.area:.3f} m^2")
