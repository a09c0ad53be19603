"""Pose math: look_at, yaw/pitch/roll, rigid matrices (OpenCV projector frame, world +Z up)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from toolkit.venue.pose import PoseError, rigid_from_matrix, world_from_look_at, world_from_yaw_pitch_roll

TOL = 1e-12


def _is_rigid(m):
    r = m[:3, :3]
    return np.allclose(r.T @ r, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(r), 1.0) and np.allclose(m[3], [0, 0, 0, 1])


def test_look_at_axes():
    m = world_from_look_at([1, 2, 3], [1, 7, 3], [0, 0, 1])
    np.testing.assert_allclose(m[:3, 2], [0, 1, 0], atol=TOL)   # +Z: optical axis
    np.testing.assert_allclose(m[:3, 1], [0, 0, -1], atol=TOL)  # +Y: picture-down = -up
    np.testing.assert_allclose(m[:3, 0], [1, 0, 0], atol=TOL)   # +X: picture-right
    np.testing.assert_allclose(m[:3, 3], [1, 2, 3], atol=TOL)
    assert _is_rigid(m)


def test_look_at_up_is_only_a_hint():
    """A non-orthogonal up is made orthogonal: picture-up is in the plane of forward and up."""
    m = world_from_look_at([0, 0, 0], [0, 1, 0], [0, 0.5, 1])
    np.testing.assert_allclose(-m[:3, 1], [0, 0, 1], atol=TOL)
    assert _is_rigid(m)


@pytest.mark.parametrize("up, fragment", [([0, 0, 0], "zero length"), ([0, 1, 0], "parallel"), ([0, -2, 0.01], "parallel")])
def test_look_at_bad_up(up, fragment):
    with pytest.raises(PoseError, match=fragment) as exc:
        world_from_look_at([0, 0, 0], [0, 1, 0], up)
    assert exc.value.key == "up"


def test_look_at_up_just_outside_the_limit_is_fine():
    a = np.radians(1.5)
    m = world_from_look_at([0, 0, 0], [0, 1, 0], [0, np.cos(a), np.sin(a)])
    assert _is_rigid(m)


def test_look_at_degenerate():
    with pytest.raises(PoseError, match="look_at equals position") as exc:
        world_from_look_at([1, 1, 1], [1, 1, 1])
    assert exc.value.key == "look_at"


def test_yaw_pitch_conventions():
    f = lambda y, p: world_from_yaw_pitch_roll([0, 0, 0], y, p, 0)[:3, 2]  # noqa: E731
    np.testing.assert_allclose(f(0, 0), [0, 1, 0], atol=TOL)
    np.testing.assert_allclose(f(90, 0), [-1, 0, 0], atol=TOL)  # counter-clockwise about +Z
    np.testing.assert_allclose(f(-90, 0), [1, 0, 0], atol=TOL)
    np.testing.assert_allclose(f(0, 90), [0, 0, 1], atol=TOL)   # pitch up
    np.testing.assert_allclose(f(0, -30), [0, np.cos(np.radians(30)), -0.5], atol=TOL)
    m = world_from_yaw_pitch_roll([0, 0, 0], 0, 0, 0)
    np.testing.assert_allclose(m[:3, 1], [0, 0, -1], atol=TOL)  # picture-down = world -Z


def test_positive_roll_turns_picture_clockwise_from_behind():
    m0 = world_from_yaw_pitch_roll([0, 0, 0], 0, 0, 0)
    m = world_from_yaw_pitch_roll([0, 0, 0], 0, 0, 90)
    # picture-right now points where picture-down pointed (world -Z), the axis is unchanged
    np.testing.assert_allclose(m[:3, 0], m0[:3, 1], atol=TOL)
    np.testing.assert_allclose(m[:3, 2], m0[:3, 2], atol=TOL)
    ml = world_from_look_at([0, 0, 0], [0, 1, 0], [0, 0, 1], roll_deg=90)
    np.testing.assert_allclose(ml, m, atol=TOL)


@given(st.floats(-180, 180), st.floats(-88, 88), st.floats(-180, 180))
def test_yaw_pitch_roll_matches_look_at(yaw, pitch, roll):
    m = world_from_yaw_pitch_roll([1, 2, 3], yaw, pitch, roll)
    assert _is_rigid(m)
    target = m[:3, 3] + 2.0 * m[:3, 2]
    ml = world_from_look_at([1, 2, 3], target, [0, 0, 1], roll)
    np.testing.assert_allclose(ml, m, atol=1e-9)


def test_rigid_matrix_accepted_and_orthonormalized():
    c = 0.7071  # typed-in cos(45 deg): off by 7e-6
    m = rigid_from_matrix([[c, -c, 0, 1], [c, c, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]])
    assert _is_rigid(m)
    np.testing.assert_allclose(m[:3, 3], [1, 2, 3])
    np.testing.assert_allclose(m[0, 0], np.sqrt(0.5), atol=1e-12)


@pytest.mark.parametrize("mat, fragment", [
    ([[1, 0, 0, 0], [0, 1, 0.1, 0], [0, 0, 1, 0], [0, 0, 0, 1]], "not orthonormal"),
    ([[2, 0, 0, 0], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]], "not orthonormal"),
    ([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]], "determinant"),
    ([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]], "determinant"),
    ([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 2]], "last row"),
])
def test_non_rigid_matrix_rejected(mat, fragment):
    with pytest.raises(PoseError, match=fragment):
        rigid_from_matrix(mat)


def test_uniform_scale_only_when_allowed():
    m = [[0, -0.001, 0, 0], [0.001, 0, 0, 0], [0, 0, 0.001, 0], [0, 0, 0, 1]]
    out = rigid_from_matrix(m, allow_scale=True)
    np.testing.assert_allclose(out, m, atol=1e-15)
    with pytest.raises(PoseError):
        rigid_from_matrix([[1, 0, 0, 0], [0, 2, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], allow_scale=True)
