import cv2
import numpy as np
import pytest

from toolkit.projection import perspective_map, pixel_centres
from toolkit.projection.camera import FisheyeCamera, PinholeCamera
from toolkit.projection.distortion import OpenCVDistortion, SeedDistortion
from toolkit.projection.kannala_brandt import KannalaBrandt

K = np.array([[800.0, 0, 318.2], [0, 790.0, 241.7], [0, 0, 1]])
DIST = OpenCVDistortion(k=(-0.21, 0.05, 0.0), p=(1e-3, -5e-4))


def test_pinhole_map_matches_cv2_undistort_points():
    cam = PinholeCamera(K, (640, 480), DIST)
    d, ok = perspective_map(cam, (640, 480))
    assert ok.all()
    uv = pixel_centres((640, 480)) * [640, 480] - 0.5
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)
    xy = cv2.undistortPoints(uv.reshape(-1, 1, 2), K, DIST.opencv_coeffs(), criteria=crit).reshape(480, 640, 2)
    np.testing.assert_allclose(d[..., :2] / d[..., 2:], xy, atol=1e-8)


def test_pinhole_project_matches_cv2_project_points(rng):
    cam = PinholeCamera(K, (640, 480), DIST)
    v = np.column_stack([rng.uniform(-0.3, 0.3, (300, 2)), np.ones(300)])
    st, ok = cam.project(v, (640, 480))
    ref, _ = cv2.projectPoints(v.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, DIST.opencv_coeffs())
    assert ok.all()
    np.testing.assert_allclose(st * [640, 480] - 0.5, ref.reshape(-1, 2), atol=1e-9)
    back, ok2 = cam.unproject(st, (640, 480))
    np.testing.assert_allclose(back, v / np.linalg.norm(v, axis=1, keepdims=True), atol=1e-12)


def test_pinhole_scales_with_size_and_masks_behind():
    cam = PinholeCamera(K, (640, 480), SeedDistortion(k=(0.05,)))
    a, _ = cam.unproject([0.3, 0.7], (640, 480))
    b, _ = cam.unproject([0.3, 0.7], (1280, 960))
    np.testing.assert_allclose(a, b, atol=1e-12)
    st, ok = cam.project(np.array([[0, 0, -1.0], [0, 0, 1.0]]), (640, 480))
    assert ok.tolist() == [False, True]


def test_fisheye_camera_matches_kannala_brandt(rng):
    lens = KannalaBrandt(300, 300, 511.5, 383.5, k=(0.02, -0.003))
    cam = FisheyeCamera(lens, (1024, 768))
    d, ok = perspective_map(cam, (1024, 768))
    st, ok2 = cam.project(d, (1024, 768))
    assert ok2[ok].all()
    assert np.abs(st - pixel_centres((1024, 768)))[ok].max() < 1e-9
    c, _ = cam.unproject([0.5, 0.5], (1024, 768))
    np.testing.assert_allclose(c, [0, 0, 1], atol=1e-15)
    half, _ = cam.unproject([0.25, 0.5], (512, 384))
    full, _ = cam.unproject([0.25, 0.5], (1024, 768))
    np.testing.assert_allclose(half, full, atol=1e-12)


@pytest.mark.gl
@pytest.mark.parametrize("cam", [
    PinholeCamera(K, (640, 480), DIST),
    PinholeCamera(K, (640, 480), SeedDistortion(k=(0.08, -0.01), p=(0.01, 0.0), q=(0.0, 0.005))),
    PinholeCamera(K, (640, 480)),
    FisheyeCamera(KannalaBrandt(150, 150, 159.5, 119.5, k=(0.02, -0.003)), (320, 240)),
], ids=["opencv", "seed", "plain", "kb"])
def test_glsl_twins(gl_ctx, cam, rng):
    from toolkit.projection.gl import gl_perspective_map, gl_project

    size = (160, 120)
    ref, ok = perspective_map(cam, size)
    got, gok = gl_perspective_map(gl_ctx, cam, size)
    assert np.mean(ok != gok) <= 0.002
    both = ok & gok
    g = got[both].astype(np.float64)
    ang = np.arctan2(np.linalg.norm(np.cross(ref[both], g), axis=-1), np.sum(ref[both] * g, -1))
    assert ang.max() <= 2e-6
    st, ok2 = cam.project(ref[ok], size)
    gst, gok2 = gl_project(gl_ctx, cam, ref[ok], size)
    assert np.mean(ok2 != gok2) <= 0.002
    assert np.abs(st - gst)[ok2 & gok2].max() <= 1e-6
