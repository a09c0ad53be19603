"""Perspective models and perspective maps (picture <-> unit view directions).

Public API::

    parse_model(spec) -> PerspectiveModel
    PerspectiveModel.unproject(st, size) -> (dirs, valid)
    PerspectiveModel.project(dirs, size) -> (st, valid)
    perspective_map(model_or_spec, size) -> (dirs (H, W, 3) float64, valid (H, W) bool)
    gl_perspective_map(ctx, model_or_spec, size) -> (dirs float32, valid)   (toolkit.projection.gl)
"""

from toolkit.projection.base import AOV_TYPES, PerspectiveModel, aov_scale, pixel_centres
from toolkit.projection.maps import perspective_map, read_map, write_map
from toolkit.projection.spec import model_names, parse_model
from toolkit.projection import models as _models  # noqa: F401  (register the models)

__all__ = ["AOV_TYPES", "PerspectiveModel", "aov_scale", "pixel_centres", "perspective_map",
           "parse_model", "model_names", "gl_perspective_map", "read_map", "write_map"]


def gl_perspective_map(ctx, model_or_spec, size):
    """GPU perspective map; see :func:`toolkit.projection.gl.gl_perspective_map`."""
    from toolkit.projection.gl import gl_perspective_map as _impl

    return _impl(ctx, model_or_spec, size)
