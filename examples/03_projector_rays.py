"""03: projector rays from the pose and the lens, reflected by the spherical mirror onto the dome.

The projector frame is OpenCV's (+X right, +Y down, +Z along the optical axis); pixel centres are
at i + 0.5. This traces five pixels of the default venue by hand (numpy only).
"""

import numpy as np

from toolkit.venue import DEFAULT_VENUE, load_venue

venue = load_venue(DEFAULT_VENUE)
proj = venue.projectors[0]
mirror = venue.mirror_by_name(proj.mirror)
dome = venue.surfaces[0]
w, h = proj.resolution
K = proj.lens.camera_matrix(proj.resolution)
world_from_projector = proj.world_from_projector()
origin = world_from_projector[:3, 3]

pixels = np.array([[w / 2, h / 2], [w / 2, 0.5], [w / 2, h * 0.35], [0.5, h / 2], [w - 0.5, h / 2]])
dirs_in_projector = np.linalg.solve(K, np.column_stack([pixels, np.ones(len(pixels))]).T).T
dirs = dirs_in_projector @ world_from_projector[:3, :3].T
dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)

c, r = np.asarray(mirror.center), mirror.radius_m
for px, d in zip(pixels, dirs):
    b = d @ (origin - c)
    disc = b * b - (np.sum((origin - c) ** 2) - r * r)
    if disc <= 0:
        print(f"pixel ({px[0]:6.1f}, {px[1]:6.1f}) -> misses the mirror (the picture is wider than the mirror)")
        continue
    p = origin + (-b - np.sqrt(disc)) * d
    n = (p - c) / r
    refl = d - 2 * (d @ n) * n
    q = p - np.asarray(dome.center)
    bb = refl @ q
    t = -bb + np.sqrt(bb * bb - (q @ q - dome.radius_m**2))
    hit = p + t * refl
    elev = np.degrees(np.arcsin((hit[2] - dome.center[2]) / dome.radius_m))
    where = f"dome at elevation {elev:5.1f} deg" if elev >= 0 else "below the dome's spring line"
    print(f"pixel ({px[0]:6.1f}, {px[1]:6.1f}) -> mirror {np.round(p, 3)} -> {where}")
