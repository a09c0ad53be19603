"""The visual-sphere rasterizer [F §1]: 3D content straight into any perspective map.

- :func:`rasterize_reference` — float64 numpy reference (small maps);
- :class:`Rasterizer` / :func:`rasterize` — GL compute-shader path with tile binning;
- :func:`load_scene` — content scenes (``builtin:demo``, JSON, mesh files).
"""

from toolkit.raster.reference import HSR_MODES, rasterize_reference
from toolkit.raster.result import RasterResult
from toolkit.raster.scene import Light, Lines, Material, Mesh, Particles, Scene, load_scene
from toolkit.raster.steps import STEPS, bstep, delta_texture, gpstep, map_derivatives, pstep

__all__ = [
    "rasterize_reference", "RasterResult", "HSR_MODES", "STEPS",
    "Scene", "Mesh", "Lines", "Particles", "Material", "Light", "load_scene",
    "bstep", "pstep", "gpstep", "delta_texture", "map_derivatives",
    "Rasterizer", "rasterize",
]


def __getattr__(name):
    if name in ("Rasterizer", "rasterize"):
        from toolkit.raster import gl_raster

        return getattr(gl_raster, name)
    raise AttributeError(name)
