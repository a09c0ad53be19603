"""Bake: what every projector pixel lights (world position, normals, mirror, path length, ids)."""
