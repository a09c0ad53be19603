"""Registers every perspective model with the spec parser (import for the side effect)."""

from toolkit.projection.spec import register_model
from toolkit.projection.universal import (
    Equidistant, Equisolid, Orthographic, Rectilinear, Stereographic, UniversalModel,
)

for _cls in (UniversalModel, Rectilinear, Stereographic, Equidistant, Equisolid, Orthographic):
    register_model(_cls)
