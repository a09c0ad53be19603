"""Lens rays: pinhole + OpenCV distortion vs cv2.projectPoints, Kannala-Brandt vs cv2.fisheye, NPP."""

import cv2
import numpy as np
import pytest

from toolkit.bake.plan import COUNTERS, reset_counters
from toolkit.bake.rays import kannala_brandt_dirs, lens_rays, npp_offsets, pinhole_dirs, pixel_centres
from toolkit.errors import InputError
from toolkit.projection.distortion import OpenCVDistortion, SeedDistortion
from toolkit.projection.kannala_brandt import KannalaBrandt

SIZE = (64, 36)
K = np.array([[70.0, 0.0, 30.0], [0.0, 70.0, 20.0], [0.0, 0.0, 1.0]])


def test_distorted_pinhole_rays_reproject_to_pixel_centres_with_cv2():
    dist = OpenCVDistortion(k=(-0.15, 0.03, 0.0, 0.01), p=(1e-3, -5e-4), s=(1e-3, 0.0, -1e-3, 0.0))
    reset_counters()
    dirs, valid = pinhole_dirs(K, SIZE, dist)
    assert COUNTERS["lens_distortion"] == 1 and valid.all()
    pts = dirs.reshape(-1, 3)
    uv, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), K, dist.opencv_coeffs())
    u, v = pixel_centres(SIZE)
    np.testing.assert_allclose(uv.reshape(-1, 2), np.c_[u.ravel(), v.ravel()], atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(pts, axis=1), 1.0, atol=1e-12)


def test_seed_distortion_rays_redistort_to_the_pixel():
    dist = SeedDistortion(k=(0.05,), p=(0.01, 0.0), q=(0.0, 0.002))
    dirs, valid = pinhole_dirs(K, SIZE, dist)
    xy = dirs[..., :2] / dirs[..., 2:]
    xd = dist.distort(xy)
    u, v = pixel_centres(SIZE)
    np.testing.assert_allclose(xd[valid][:, 0] * K[0, 0] + K[0, 2], u[valid], atol=1e-7)
    np.testing.assert_allclose(xd[valid][:, 1] * K[1, 1] + K[1, 2], v[valid], atol=1e-7)


def test_kannala_brandt_rays_reproject_with_cv2_fisheye():
    kb = KannalaBrandt(20.0, 20.0, 31.5, 17.5, k=(0.02, -0.01, 0.0, 0.0))
    dirs, valid = kannala_brandt_dirs(kb, SIZE)
    assert valid.mean() > 0.9
    valid &= dirs[..., 2] > 0.05  # cv2.fisheye.projectPoints handles only forward rays (theta < 90 deg)
    pts = dirs[valid].reshape(-1, 1, 3)
    uv, _ = cv2.fisheye.projectPoints(pts, np.zeros(3), np.zeros(3), kb.camera_matrix(), np.array(kb.k, float))
    u, v = pixel_centres(SIZE, offset=0.0)  # cv2 convention: the centre of pixel (0, 0) is (0, 0)
    np.testing.assert_allclose(uv.reshape(-1, 2), np.c_[u[valid], v[valid]], atol=1e-6)


def test_npp_offsets_follow_the_incidence_table():
    d = np.array([[0.0, 0.0, 1.0], [np.sin(np.radians(30)), 0.0, np.cos(np.radians(30))],
                  [np.sin(np.radians(45)), 0.0, np.cos(np.radians(45))], [1.0, 0.0, 0.0]])
    o = npp_offsets(d, [0, 30, 60, 90], [0.0, 0.001, 0.003, 0.006])
    np.testing.assert_allclose(o[:, 2], [0.0, 0.001, 0.002, 0.006], atol=1e-12)
    assert (o[:, :2] == 0).all()
    with pytest.raises(InputError, match="incidence_deg must increase"):
        npp_offsets(d, [0, 30, 20], [0.0, 0.1, 0.2])


def test_venue_lens_effects_gate_distortion_and_npp(small_venue):
    def with_npp(d):
        lens = d["projectors"][1]["lens"]
        lens["npp"] = {"incidence_deg": [0, 45], "offset_m": [0.0, 0.01]}
        lens.setdefault("distortion", {"model": "opencv", "k": [-0.1]})
    venue, _ = small_venue("room-mapping", edit=with_npp)
    lens = venue.projectors[1].lens
    size = tuple(venue.projectors[1].resolution)
    reset_counters()
    plain = lens_rays(lens, size, effects=frozenset())
    assert COUNTERS["lens_distortion"] == 0 and COUNTERS["npp"] == 0
    assert (plain.origins == 0).all()
    full = lens_rays(lens, size, effects=frozenset({"lens_distortion", "npp"}))
    assert COUNTERS["lens_distortion"] == 1 and COUNTERS["npp"] == 1
    assert full.origins[..., 2].max() > 0 and np.abs(full.dirs - plain.dirs).max() > 1e-4
