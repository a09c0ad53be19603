"""Quality figures against hand computations: a projector square on a wall, turned, and at a dome's centre."""

from __future__ import annotations

import math

import numpy as np
import pytest

from toolkit.bake.passes import bake_projector
from toolkit.maps.blend import CoverageLocator
from toolkit.preview.light import picture_solid_angle, projector_light, gain
from toolkit.preview.quality import angular_density, footprint_figures, pixel_quality, uniformity


def _load(tmp_path, venues, d):
    from toolkit.venue import load_venue

    return load_venue(venues.write(tmp_path, d))


def _quality(v, eye, scale=1.0):
    b = bake_projector(v, v.projectors[0])
    loc = CoverageLocator(b.world_position, b.hit, b.surface_id, normals=b.surface_normal)
    return b, pixel_quality(b, loc, eye, scale=scale)


def test_footprint_figures_of_a_known_parallelogram():
    du = np.array([[0.02, 0.0, 0.0]])
    dv = np.array([[0.0, 0.0, 0.005]])
    pm, st, ok = footprint_figures(du, dv)
    assert ok.all()
    assert pm[0] == pytest.approx(1.0 / math.sqrt(0.02 * 0.005))
    assert st[0] == pytest.approx(4.0)
    # a sheared footprint: singular values of [[1, 1], [0, 1]] are the golden ratio and its inverse
    pm, st, _ = footprint_figures(np.array([[1.0, 0, 0]]), np.array([[1.0, 1.0, 0]]))
    assert pm[0] == pytest.approx(1.0)
    assert st[0] == pytest.approx(((1 + math.sqrt(5)) / 2) ** 2)
    # degenerate footprints are masked, not NaN
    pm, st, ok = footprint_figures(np.zeros((1, 3)), np.zeros((1, 3)))
    assert not ok.any() and np.isfinite(pm).all() and np.isfinite(st).all()


def test_square_on_a_wall(tmp_path, venues):
    """Pinhole square to a wall at D: every pixel lands as a square of D / fx metres."""
    d, t, w = 3.0, 1.5, 160
    v = _load(tmp_path, venues, venues.plane(distance=d, throw=t, size=(w, 90)))
    eye = np.array([0.0, 1.0, 1.5])
    b, q = _quality(v, eye)
    fx = t * w
    ok = q["valid"]
    assert ok.mean() > 0.95
    np.testing.assert_allclose(q["px_per_m"][ok], fx / d, rtol=1e-9)
    np.testing.assert_allclose(q["stretch"][ok], 1.0, atol=1e-9)
    # seen from the eye: the footprint (D/fx)^2 with normal -Y subtends A |cos| / r^2
    rel = b.world_position - eye
    r = np.linalg.norm(rel, axis=-1)
    cos_v = np.abs(rel[..., 1]) / r
    expect = (math.pi / 180) / np.sqrt((d / fx) ** 2 * cos_v / r ** 2)
    np.testing.assert_allclose(q["px_per_deg"][ok], expect[ok], rtol=1e-9)
    # on the axis: fx * (distance eye-wall) / D pixels per radian
    centre = (45, 80)
    assert q["px_per_deg"][centre] == pytest.approx(fx * 2.0 / d * math.pi / 180, rel=1e-4)
    # incidence: the angle of the pixel's ray
    uu = (np.arange(w) + 0.5 - w / 2) / fx
    vv = (np.arange(90) + 0.5 - 45) / fx
    ang = np.degrees(np.arctan(np.hypot(uu[None, :], vv[:, None])))
    np.testing.assert_allclose(q["incidence_deg"][ok], ang[ok], atol=1e-6)


def test_density_scales_with_the_simulated_resolution(tmp_path, venues):
    """A bake at half the resolution stands for the full one: densities / scale, stretch unchanged."""
    v = _load(tmp_path, venues, venues.plane(yaw_deg=30.0, size=(80, 46)))
    eye = np.array([0.0, 1.0, 1.5])
    _, half = _quality(v, eye, scale=0.5)
    v2 = _load(tmp_path / "full", venues, venues.plane(yaw_deg=30.0, size=(160, 92)))
    _, full = _quality(v2, eye)
    for k in ("px_per_m", "px_per_deg", "stretch"):
        a = np.median(half[k][half["valid"]])
        b = np.median(full[k][full["valid"]])
        assert a == pytest.approx(b, rel=2e-2), k


def test_turned_projector_on_a_wall(tmp_path, venues):
    """Turned by a: at the picture centre the footprint is stretched by 1 / cos a along the turn."""
    d, t, w, a = 3.0, 1.5, 160, 40.0
    v = _load(tmp_path, venues, venues.plane(distance=d, throw=t, size=(w, 90), yaw_deg=a))
    b, q = _quality(v, np.array([0.0, 1.0, 1.5]))
    fx = t * w
    c = (45, 80)  # the pixel at (80.5, 45.5): half a pixel from the principal point
    ca = math.cos(math.radians(a))
    assert q["stretch"][c] == pytest.approx(1.0 / ca, rel=2e-2)
    assert q["px_per_m"][c] == pytest.approx(fx / d * math.sqrt(ca), rel=2e-2)
    assert q["incidence_deg"][c] == pytest.approx(a, abs=0.3)


def test_projector_at_a_domes_centre(tmp_path, venues):
    """At the centre of a dome of radius R, a pinhole's pixel at angle theta off axis lands
    R cos^2(theta) / fx radially and R cos(theta) / fx tangentially, head-on."""
    r_m, t, w = 2.5, 0.8, 160
    v = _load(tmp_path, venues, venues.dome(radius=r_m, throw=t, size=(w, w)))
    eye = np.zeros(3) + np.array([0.0, 0.0, 1e-9])
    b, q = _quality(v, eye)
    fx = t * w
    ok = q["valid"].copy()
    assert ok.mean() > 0.95
    edge = ok.copy()
    ok[[0, -1], :] = ok[:, [0, -1]] = False  # the picture border: one-sided differences, O(1 / fx) off
    u = (np.arange(w) + 0.5 - w / 2) / fx
    th = np.arctan(np.hypot(u[None, :], u[:, None]))
    c = np.cos(th)
    np.testing.assert_allclose(q["px_per_m"][ok], (fx / (r_m * c ** 1.5))[ok], rtol=2e-3)
    np.testing.assert_allclose(q["stretch"][ok], (1.0 / c)[ok], rtol=2e-3)
    np.testing.assert_allclose(q["px_per_deg"][ok], (fx * math.pi / 180 / c ** 1.5)[ok], rtol=2e-3)
    np.testing.assert_allclose(q["incidence_deg"][ok], 0.0, atol=1e-4)
    np.testing.assert_allclose(q["stretch"][edge], (1.0 / c)[edge], rtol=1e-2)


def test_illuminance_of_a_dome_and_a_wall(tmp_path, venues):
    """Lux: lumens / Omega candela, times cos / d^2. Uniform on a dome from its centre; cos^3 on a wall."""
    lm = 3000.0
    r_m, t, w = 2.5, 0.8, 64
    v = _load(tmp_path, venues, venues.dome(radius=r_m, throw=t, size=(w, w), lumens=lm))
    b = bake_projector(v, v.projectors[0])
    # the picture's solid angle: a rectangular pyramid of half-angles atan(W / 2 fx)
    half = math.atan(w / (2 * t * w))
    omega = 4 * math.asin(math.sin(half) ** 2)
    assert picture_solid_angle(v.projectors[0], v.effects, (w, w)) == pytest.approx(omega, rel=2e-3)
    light = projector_light(v.projectors[0], b, v.effects)
    assert light.lumens_given
    uu, vv = np.meshgrid(np.arange(w) + 0.5, np.arange(w) + 0.5)
    lux = gain(v.effects, light, b, uu[b.hit], vv[b.hit])
    np.testing.assert_allclose(lux, lm / light.intensity_cd ** 0 / omega / r_m ** 2, rtol=3e-3)
    assert uniformity(lux, np.ones(lux.shape, bool)) == pytest.approx(1.0, abs=1e-6)

    d = 3.0
    v = _load(tmp_path / "wall", venues, venues.plane(distance=d, throw=1.5, size=(160, 90), lumens=lm))
    b = bake_projector(v, v.projectors[0])
    light = projector_light(v.projectors[0], b, v.effects)
    uu, vv = np.meshgrid(np.arange(160) + 0.5, np.arange(90) + 0.5)
    lux = gain(v.effects, light, b, uu[b.hit], vv[b.hit])
    x = (uu[b.hit] - 80) / 240
    y = (vv[b.hit] - 45) / 240
    cos = 1 / np.sqrt(1 + x * x + y * y)
    np.testing.assert_allclose(lux, light.intensity_cd * cos ** 3 / d ** 2, rtol=1e-6)
    assert b.hit.all()
    corner = 1 / math.sqrt(1 + (79.5 / 240) ** 2 + (44.5 / 240) ** 2)
    centre = 1 / math.sqrt(1 + (0.5 / 240) ** 2 + (0.5 / 240) ** 2)
    assert uniformity(lux, np.ones(lux.shape, bool)) == pytest.approx((corner / centre) ** 3, rel=1e-6)


def test_angular_density_is_the_projected_footprint():
    """The determinant form equals the definition: the footprint projected onto the plane normal to
    the eye's ray, over the distance (a_u = (I - r r^T) du / |S - O|), on random footprints,
    near-radial ones included (where the projection cancels almost everything); both are float64."""
    rng = np.random.default_rng(7)
    n = 4000
    pts = rng.normal(size=(n, 3)) * 3.0
    eye = np.array([0.3, -0.2, 1.1])
    du = rng.normal(size=(n, 3)) * 1e-3
    dv = rng.normal(size=(n, 3)) * 1e-3
    rel = pts - eye
    r = rel / np.linalg.norm(rel, axis=1, keepdims=True)
    du[:50] = r[:50] * 1e-3 + rng.normal(size=(50, 3)) * 1e-7  # nearly along the ray: a thin sliver seen
    dist = np.linalg.norm(rel, axis=1)
    au = (du - np.sum(du * r, 1)[:, None] * r) / dist[:, None]
    av = (dv - np.sum(dv * r, 1)[:, None] * r) / dist[:, None]
    want = (np.pi / 180.0) / np.sqrt(np.linalg.norm(np.cross(au, av), axis=1))
    pd, ok = angular_density(pts, du, dv, eye)
    assert ok.all()
    np.testing.assert_allclose(pd[50:], want[50:], rtol=1e-12)
    np.testing.assert_allclose(pd[:50], want[:50], rtol=1e-6)  # the definition loses digits there
    assert pd[:50].min() > 10 * np.median(pd)  # a sliver: many pixels per degree


def test_angular_density_masks_the_eye_itself():
    pd, ok = angular_density(np.zeros((1, 3)), np.array([[0.01, 0, 0]]), np.array([[0, 0.01, 0]]), np.zeros(3))
    assert not ok[0] and pd[0] == 0.0 and np.isfinite(pd).all()


def test_solid_angle_of_a_fisheye_picture(tmp_path, venues):
    """An equidistant 180-degree fisheye on a square picture (theta = k r, k = (pi / 2) / (H / 2)):
    dOmega = sin(theta) / r * k dA, integrated finely over the square (corners up to 127 degrees)."""
    from toolkit.venue import load_venue

    n = 128
    d = venues.repo("fisheye-dome", size=(n, n))
    v = load_venue(venues.write(tmp_path, d))
    omega = picture_solid_angle(v.projectors[0], v.effects, (n, n))
    k = (math.pi / 2) / (n / 2)
    x = (np.arange(4 * n) + 0.5) / 4 - n / 2
    r = np.hypot(x[None, :], x[:, None])
    expect = float(np.sum(np.sin(k * r) / r * k) / 16)
    assert omega == pytest.approx(expect, rel=5e-3)
