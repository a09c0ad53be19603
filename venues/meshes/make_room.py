"""Regenerate ``room.obj``: a small room/facade for ``room-mapping.yaml`` (run with the venv python).

Geometry in the venue's world frame (metres, +Z up): a back wall 8 m x 3 m at y = +3 facing -Y
(tessellated 32 x 12), a floor 8 m x 4 m, two pillars 0.6 x 0.6 x 3 m against the wall and a
plinth 1.2 x 0.8 x 0.8 m on the floor (boxes open at the back and bottom, so no face lies on the wall
or the floor). The file is written in centimetres with +Y up (as many
modelling tools export), so the venue's ``unit: cm`` and ``up_axis: "+Y"`` are exercised.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh


def grid(origin, u, v, nu, nv):
    """A (nu x nv)-cell quad grid spanned by vectors u, v; normal along u x v."""
    i, j = np.meshgrid(np.arange(nu + 1), np.arange(nv + 1), indexing="xy")
    verts = np.asarray(origin) + (i.reshape(-1, 1) / nu) * u + (j.reshape(-1, 1) / nv) * v
    faces = []
    for r in range(nv):
        for c in range(nu):
            a = r * (nu + 1) + c
            faces += [[a, a + 1, a + nu + 2], [a, a + nu + 2, a + nu + 1]]
    return trimesh.Trimesh(verts, np.array(faces), process=False)


def room() -> trimesh.Trimesh:
    parts = [
        # back wall, normal -Y: u = +X, v = +Z gives u x v = -Y
        grid([-4.0, 3.0, 0.0], np.array([8.0, 0, 0]), np.array([0, 0, 3.0]), 32, 12),
        # floor, normal +Z
        grid([-4.0, -1.0, 0.0], np.array([8.0, 0, 0]), np.array([0, 4.0, 0]), 16, 8),
    ]
    for x in (-1.5, 1.5):
        parts.append(open_box((0.6, 0.6, 3.0), (x, 2.7, 1.5)))
    parts.append(open_box((1.2, 0.8, 0.8), (0.0, 1.6, 0.4)))
    return trimesh.util.concatenate(parts)


def open_box(extents, centre) -> trimesh.Trimesh:
    """A box without its back (+Y) and bottom (-Z) faces, which would lie on the wall and the floor."""
    b = trimesh.creation.box(extents=extents)
    b.apply_translation(centre)
    n = b.face_normals
    keep = ~((n[:, 1] > 0.5) | (n[:, 2] < -0.5))
    return trimesh.Trimesh(b.vertices, b.faces[keep], process=False)


def main() -> None:
    m = room()
    world = np.asarray(m.vertices)
    # world (x, y, z) metres, +Z up  ->  file (x, z, -y) centimetres, +Y up
    file_xyz = np.column_stack([world[:, 0], world[:, 2], -world[:, 1]]) * 100.0
    out = Path(__file__).with_name("room.obj")
    lines = ["# vstk room-mapping example: back wall, floor, two pillars, a plinth; centimetres, +Y up"]
    lines += [f"v {x:.3f} {y:.3f} {z:.3f}" for x, y, z in file_xyz]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(m.faces)]
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out} ({len(m.faces)} faces, {out.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
