"""Shading [S]: lighting models (numpy twins of ``shaders/shading/``), bump mapping, textures."""

from toolkit.shading.lighting import bump_normal, light_vectors, shade

__all__ = ["shade", "light_vectors", "bump_normal"]
