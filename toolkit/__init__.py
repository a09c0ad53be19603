"""Visual Sphere Toolkit: projection mapping and dome rendering into any projector geometry.

Data flow, one sub-package a stage::

    venue -> bake -> maps -> raster -> (shading) -> runtime / preview
              ^        ^
          projection (perspective models shared by every stage)

``toolkit.gl`` holds the GL context and shader loading that the GPU paths are given explicitly.
"""

__version__ = "0.1.0"
