import cv2
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from tolerances import ROUND_TRIP_F64
from toolkit.projection.distortion import OpenCVDistortion, SeedDistortion

K_ID = np.eye(3)


def _cv_project(d: OpenCVDistortion, xy):
    pts = np.concatenate([xy, np.ones((len(xy), 1))], axis=1).reshape(-1, 1, 3)
    out, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), K_ID, d.opencv_coeffs())
    return out.reshape(-1, 2)


CASES = [
    OpenCVDistortion(k=(-0.28, 0.07)),
    OpenCVDistortion(k=(0.1, -0.02, 0.003), p=(1e-3, -5e-4)),
    OpenCVDistortion(k=(0.2, 0.01, 0.0, 0.05, 0.002, 0.0001), p=(2e-3, 1e-3), s=(1e-3, -2e-4, 5e-4, 1e-4)),
    OpenCVDistortion(s=(0.01, 0.0, -0.01, 0.002)),
]


@pytest.mark.parametrize("d", CASES, ids=repr)
def test_opencv_distort_matches_cv2_project_points(d, rng):
    xy = rng.uniform(-0.6, 0.6, size=(500, 2))
    np.testing.assert_allclose(d.distort(xy), _cv_project(d, xy), atol=1e-12, rtol=0)


@pytest.mark.parametrize("d", CASES, ids=repr)
def test_opencv_undistort_round_trip_and_cv2(d, rng):
    xy = rng.uniform(-0.5, 0.5, size=(500, 2))
    xd = d.distort(xy)
    xu, ok = d.undistort(xd)
    assert ok.all()
    assert np.abs(xu - xy).max() <= ROUND_TRIP_F64
    # cv2's iterative undistortPoints, run to a tight criterion, agrees
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15)
    cvu = cv2.undistortPoints(xd.reshape(-1, 1, 2), K_ID, d.opencv_coeffs(), R=None, P=None, criteria=crit).reshape(-1, 2)
    assert np.abs(cvu - xu).max() < 1e-7


def test_opencv_jacobian_matches_finite_differences(rng):
    d = CASES[2]
    xy = rng.uniform(-0.5, 0.5, size=(50, 2))
    h = 1e-6
    num = np.stack([(d.distort(xy + [h, 0]) - d.distort(xy - [h, 0])) / (2 * h),
                    (d.distort(xy + [0, h]) - d.distort(xy - [0, h])) / (2 * h)], axis=-1)
    np.testing.assert_allclose(d.jacobian(xy), num, atol=1e-7)


def test_undistort_masks_beyond_the_fold():
    # barrel r(1 + k1 r^2) has its maximum r_d at r = 1/sqrt(-3 k1)
    k1 = -0.3
    d = OpenCVDistortion(k=(k1,))
    r_fold = 1 / np.sqrt(-3 * k1)
    rd_max = r_fold * (1 + k1 * r_fold**2)
    xd = np.array([[0.5 * rd_max, 0.0], [0.999 * rd_max, 0.0], [1.05 * rd_max, 0.0], [np.nan, 0.0]])
    xu, ok = d.undistort(xd)
    assert ok.tolist() == [True, True, False, False]
    assert np.all(np.isfinite(xu)) and np.all(xu[~ok] == 0)
    assert np.all(np.abs(xu[ok, 0]) < r_fold)  # the monotone branch, not the folded one
    np.testing.assert_allclose(d.distort(xu[ok]), xd[ok], atol=1e-12)


def test_rational_denominator_pole_masked():
    d = OpenCVDistortion(k=(0, 0, 0, -1.0))  # denominator 1 - r2 vanishes at r = 1
    out, ok = d.distort_valid(np.array([[0.5, 0.0], [1.0, 0.0], [0.0, 1.2]]))
    assert ok.tolist() == [True, False, False]
    assert np.all(np.isfinite(out)) and np.all(out[~ok] == 0)


def _seed_independent(k, p, q, xy):
    # straight transcription of eq. (38), one point at a time
    out = []
    for fx, fy in xy:
        r = fx * fx + fy * fy
        rad = sum(kn * r ** (n + 1) for n, kn in enumerate(k))
        pf = p[0] * fx + p[1] * fy
        out.append((fx + rad * fx + pf * fx + q[0] * r, fy + rad * fy + pf * fy + q[1] * r))
    return np.array(out)


def test_seed_distortion_matches_eq38(rng):
    k, p, q = (0.12, -0.03, 0.004), (0.01, -0.02), (0.005, 0.003)
    d = SeedDistortion(k=k, p=p, q=q)
    xy = rng.uniform(-0.7, 0.7, size=(200, 2))
    np.testing.assert_allclose(d.distort(xy), _seed_independent(k, p, q, xy), atol=1e-14)
    xu, ok = d.undistort(d.distort(xy))
    assert ok.all() and np.abs(xu - xy).max() <= ROUND_TRIP_F64


def test_seed_is_not_opencv():
    # same numbers, different models: the tangential/prism terms differ
    a = SeedDistortion(k=(0.1,), p=(0.01, 0.02), q=(0.0, 0.0)).distort([0.3, 0.2])
    b = OpenCVDistortion(k=(0.1,), p=(0.01, 0.02)).distort([0.3, 0.2])
    assert np.abs(a - b).max() > 1e-3


@settings(max_examples=60, deadline=None)
@given(k1=st.floats(-0.3, 0.3), k2=st.floats(-0.05, 0.05), p1=st.floats(-0.01, 0.01),
       p2=st.floats(-0.01, 0.01), s1=st.floats(-0.01, 0.01), x=st.floats(-0.5, 0.5), y=st.floats(-0.5, 0.5))
def test_property_round_trip(k1, k2, p1, p2, s1, x, y):
    d = OpenCVDistortion(k=(k1, k2), p=(p1, p2), s=(s1,))
    xd = d.distort([x, y])
    xu, ok = d.undistort(xd)
    assert np.all(np.isfinite(xu))
    if ok:
        assert np.abs(d.distort(xu) - xd).max() <= 1e-11
        # where the map is monotone along the ray to the point, the inverse is the original point
        if np.linalg.det(d.jacobian([x, y])) > 0.05:
            assert np.abs(xu - [x, y]).max() <= ROUND_TRIP_F64


def test_shapes_are_kept():
    d = OpenCVDistortion(k=(0.1,))
    assert d.distort([0.1, 0.2]).shape == (2,)
    xu, ok = d.undistort(np.zeros((3, 4, 2)))
    assert xu.shape == (3, 4, 2) and ok.shape == (3, 4)
    with pytest.raises(ValueError, match="at most 6"):
        OpenCVDistortion(k=(0,) * 7)
