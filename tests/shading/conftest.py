"""Fixtures of the shading tests (the same test maps as tests/raster); helpers live in ``raster_helpers.py`` (import mode is importlib)."""

import sys
from pathlib import Path

import pytest

for _p in (Path(__file__).resolve().parents[1] / "raster", Path(__file__).resolve().parents[1]):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import raster_helpers as rh  # noqa: E402


@pytest.fixture
def fisheye():
    def make(size=(64, 48), fov_deg=180.0, rot=rh.WORLD_FROM_CAM_X):
        return rh.MapMaker(rh.fisheye_dirs, size, fov_deg=fov_deg, rot=rot)
    return make


@pytest.fixture
def rectilinear():
    def make(size=(64, 48), fov_deg=90.0, rot=rh.WORLD_FROM_CAM_X):
        return rh.MapMaker(rh.rectilinear_dirs, size, fov_deg=fov_deg, rot=rot)
    return make


@pytest.fixture
def equirect():
    def make(size=(64, 32)):
        return rh.MapMaker(rh.equirect_dirs, size)
    return make
