"""Lens math: throw ratio <-> field of view, the camera matrix and its shift sign, OpenCV coefficient order."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from toolkit.venue import lens
from toolkit.venue.schema import OpenCVDistortion, PinholeLens


@given(st.floats(0.1, 20.0), st.integers(16, 8192), st.integers(16, 8192), st.sampled_from(lens.FOV_TYPES))
def test_throw_ratio_fov_round_trip(tr, w, h, kind):
    fov = lens.fov_from_throw_ratio(tr, (w, h), kind)
    assert 0 < fov < 180
    assert lens.throw_ratio_from_fov(fov, (w, h), kind) == pytest.approx(tr, rel=1e-10)


def test_fov_against_independent_geometry():
    # throw ratio 1: a 1 m wide picture at 1 m; 16:9 -> 0.5625 m high, diagonal sqrt(1 + 0.5625^2)
    w, h = 1920, 1080
    assert lens.fov_from_throw_ratio(1.0, (w, h), "horizontal") == pytest.approx(2 * np.degrees(np.arctan(0.5)))
    assert lens.fov_from_throw_ratio(1.0, (w, h), "vertical") == pytest.approx(2 * np.degrees(np.arctan(0.28125)))
    d = np.hypot(1.0, 0.5625)
    assert lens.fov_from_throw_ratio(1.0, (w, h), "diagonal") == pytest.approx(2 * np.degrees(np.arctan(d / 2)))


def test_camera_matrix_contract():
    k = lens.camera_matrix(1.5, (1920, 1080), (0.1, 0.5))
    np.testing.assert_allclose(k, [[2880, 0, 960 - 192], [0, 2880, 540 + 540], [0, 0, 1]])


def test_shift_moves_picture_right_and_up():
    w, h = 1000, 500
    k = lens.camera_matrix(1.0, (w, h), (0.2, 0.3))
    centre_ray = np.linalg.solve(k, [w / 2, h / 2, 1.0])  # direction of the picture's centre, projector frame
    assert centre_ray[0] > 0   # +X is picture-right
    assert centre_ray[1] < 0   # +Y is picture-down, so negative = up
    np.testing.assert_allclose(centre_ray[:2], [0.2, -0.3 * h / w], atol=1e-12)


def test_pinhole_from_fov_equals_throw_ratio():
    res = (1920, 1200)
    a = PinholeLens(type="pinhole", fov_deg=60.0, fov_type="vertical")
    tr = a.throw_ratio_for(res)
    b = PinholeLens(type="pinhole", throw_ratio=tr)
    np.testing.assert_allclose(a.camera_matrix(res), b.camera_matrix(res), atol=1e-9)
    assert a.fov_deg_for(res)["vertical"] == pytest.approx(60.0)


def test_opencv_coefficient_order_matches_cv2():
    cv2 = pytest.importorskip("cv2")
    d = OpenCVDistortion(model="opencv", k=(0.1, -0.05, 0.01), p=(0.002, -0.003), s=(0.001, 0.0, -0.002, 0.0))
    x, y = 0.3, -0.2
    r2 = x * x + y * y
    k1, k2, k3 = d.k
    p1, p2 = d.p
    s1, s2, s3, s4 = d.s
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) + s1 * r2 + s2 * r2**2
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y + s3 * r2 + s4 * r2**2
    uv, _ = cv2.projectPoints(np.array([[x, y, 1.0]]), np.zeros(3), np.zeros(3), np.eye(3), d.coefficients())
    np.testing.assert_allclose(uv.reshape(2), [xd, yd], atol=1e-12)


@pytest.mark.parametrize("module", ["toolkit.venue.lens", "toolkit.venue.pose", "toolkit.venue.errors"])
def test_doctests(module):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module))
    assert result.attempted > 0 and result.failed == 0
