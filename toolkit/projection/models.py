"""Registers every perspective model with the spec parser (import for the side effect)."""

from toolkit.projection.dome import FullDome
from toolkit.projection.lenses import EllipsoidLens, ObliquePlane, SphereFisheye
from toolkit.projection.offaxis import OffAxisScreen
from toolkit.projection.screens import NScreen, VRSideBySide
from toolkit.projection.spec import register_model
from toolkit.projection.sphere360 import CubeMap, CurvedPanorama, Equirectangular
from toolkit.projection.universal import (
    Equidistant, Equisolid, Orthographic, Rectilinear, Stereographic, UniversalModel,
)

ALL_MODELS = (UniversalModel, Rectilinear, Stereographic, Equidistant, Equisolid, Orthographic,
              CurvedPanorama, FullDome, Equirectangular, CubeMap, NScreen, VRSideBySide,
              SphereFisheye, EllipsoidLens, ObliquePlane, OffAxisScreen)

for _cls in ALL_MODELS:
    register_model(_cls)
