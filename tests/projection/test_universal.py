import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from tolerances import ROUND_TRIP_F64
from toolkit.errors import InputError
from toolkit.projection import AOV_TYPES, aov_scale, parse_model, perspective_map, pixel_centres
from toolkit.projection.universal import UniversalModel, fov_max_deg


@st.composite
def universal_models(draw):
    k = draw(st.floats(-1.0, 1.0))
    fmax = fov_max_deg(k)
    hi = min(360.0, fmax * (0.999 if k >= 0.5 else 1.0))
    fov = draw(st.floats(1.0, hi))
    l = draw(st.floats(0.0, 1.0))  # noqa: E741
    s = draw(st.floats(0.8, 1.0))
    fov_type = draw(st.sampled_from(AOV_TYPES))
    return UniversalModel(fov=fov, k=k, l=l, s=s, fov_type=fov_type)


SIZES = st.sampled_from([(1920, 1080), (1024, 1024), (720, 1280), (3, 2)])


@settings(max_examples=300, deadline=None)
@given(m=universal_models(), size=SIZES, s=st.floats(0, 1), t=st.floats(0, 1))
def test_round_trip_picture(m, size, s, t):
    d, ok = m.unproject([s, t], size)
    assert np.all(np.isfinite(d))
    if not ok:
        assert np.all(d == 0)
        return
    assert abs(np.linalg.norm(d) - 1) < 1e-15 * 4
    st_back, ok2 = m.project(d, size)
    assert np.all(np.isfinite(st_back))
    sin_theta = np.hypot(d[0], d[1])
    assume(sin_theta > 1e-5 or d[2] > 0)  # the back ring of a 360 view is multi-valued
    assert ok2
    # conditioning: near the back point components of d carry absolute rounding ~1e-16
    tol = ROUND_TRIP_F64 if d[2] > -0.999 else ROUND_TRIP_F64 + 1e-14 / sin_theta
    assert np.abs(st_back - [s, t]).max() <= tol


@settings(max_examples=300, deadline=None)
@given(m=universal_models(), size=SIZES, x=st.floats(-1, 1), y=st.floats(-1, 1), z=st.floats(-1, 1))
def test_round_trip_direction(m, size, x, y, z):
    v = np.array([x, y, z])
    n = np.linalg.norm(v)
    assume(n > 1e-3)
    v = v / n
    st_, ok = m.project(v, size)
    assert np.all(np.isfinite(st_))
    if not ok:
        return
    assume(np.hypot(v[0], v[1]) > 1e-5 or v[2] > 0)
    d, ok2 = m.unproject(st_, size)
    assert ok2
    assert np.abs(d - v).max() <= ROUND_TRIP_F64


def _printed_eq25(m, v):
    # the seed's (25) as printed: theta and R from the unscaled v, the (1, m) factor last
    vx, vy, vz = v
    theta = np.arccos(vz / np.sqrt(vx**2 + m.l * vy**2 + vz**2))
    r = np.tan(m.k * theta) / np.tan(m.k * m.h)
    return np.array([vx, vy]) * r / np.sqrt(vx**2 + m.l * vy**2) * np.array([1.0, m.m])


def test_printed_inverse_is_not_exact_but_ours_is():
    size = (1000, 1000)
    m = UniversalModel(fov=200, k=0.3, l=0.5, s=0.85)
    f = np.array([0.3, 0.6])
    st_ = (f / aov_scale("horizontal", size) + 1) / 2
    d, _ = m.unproject(st_, size)
    assert np.abs(_printed_eq25(m, d) - f).max() > 1e-3
    assert np.abs(m.project(d, size)[0] - st_).max() < 1e-14
    # with s = 1 (or l = 1) the printed one is right
    m1 = UniversalModel(fov=200, k=0.3, l=0.5, s=1.0)
    d1, _ = m1.unproject(st_, size)
    assert np.abs(_printed_eq25(m1, d1) - f).max() < 1e-12


@pytest.mark.parametrize("spec,k", [("rectilinear", 1), ("stereographic", 0.5), ("fisheye", 0),
                                     ("equisolid", -0.5), ("orthographic", -1)])
def test_presets_radial_laws(spec, k):
    m = parse_model(spec + ":fov=120")
    size = (101, 101)
    h = np.radians(60)
    r = np.linspace(0, 1, 11)
    st_ = np.stack([(r + 1) / 2, np.full_like(r, 0.5)], -1)
    d, ok = m.unproject(st_, size)
    theta = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
    law = {1: lambda t: np.tan(t) / np.tan(h), 0.5: lambda t: np.tan(t / 2) / np.tan(h / 2),
           0: lambda t: t / h, -0.5: lambda t: np.sin(t / 2) / np.sin(h / 2), -1: lambda t: np.sin(t) / np.sin(h)}[k]
    assert ok.all()
    np.testing.assert_allclose(law(theta), r, atol=1e-12)


def test_rectilinear_is_eq28():
    size = (640, 480)
    m = parse_model("rectilinear:fov=75,fov_type=vertical")
    st_ = pixel_centres(size)
    f = (2 * st_ - 1) * aov_scale("vertical", size)
    ref = np.concatenate([f, np.full(f.shape[:-1] + (1,), 1 / np.tan(np.radians(75) / 2))], -1)
    ref /= np.linalg.norm(ref, axis=-1, keepdims=True)
    d, ok = perspective_map(m, size)
    assert ok.all() and np.abs(d - ref).max() < 1e-15 * 8


def test_aov_types():
    assert aov_scale("horizontal", (200, 100)).tolist() == [1.0, 0.5]
    assert aov_scale("horizontal4x3", (200, 100)).tolist() == [1.5, 0.75]
    np.testing.assert_allclose(aov_scale("diagonal", (300, 400)), [0.6, 0.8])
    # the diagonal corner of a diagonal-AOV fisheye lies at fov/2
    m = parse_model("fisheye:fov=150,fov_type=diagonal")
    d, ok = m.unproject([0.0, 0.0], (300, 400))
    assert np.degrees(np.arccos(d[2])) == pytest.approx(75, abs=1e-12)
    with pytest.raises(InputError, match="allowed: horizontal, vertical, diagonal, horizontal4x3"):
        parse_model("fisheye:fov_type=sideways")


def test_limits_are_input_errors():
    with pytest.raises(InputError, match=r"must be in \(0, 180\) for k=1"):
        parse_model("rectilinear:fov=180")
    with pytest.raises(InputError, match=r"\(0, 180\]"):
        parse_model("orthographic:fov=181")
    with pytest.raises(InputError, match="outside"):
        parse_model("universal:k=1.5")
    with pytest.raises(InputError, match="outside"):
        parse_model("universal:s=0.5")
    parse_model("universal:fov=360,k=0.49")  # allowed: under 180/0.5
    parse_model("equisolid:fov=360")


def test_spec_round_trip():
    for spec in ["universal:fov=270,k=0.32,l=0.62,s=0.86", "fisheye:fov=180", "rectilinear:fov=90,fov_type=vertical"]:
        m = parse_model(spec)
        assert parse_model(m.spec()) == m
