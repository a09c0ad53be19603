"""Every model: spec round trip, picture round trips, and its defining formula checked independently."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from tolerances import ROUND_TRIP_F64
from toolkit.errors import InputError
from toolkit.projection import model_names, parse_model, perspective_map, pixel_centres

SPECS = [
    "universal:fov=270,k=0.32,l=0.62,s=0.86", "rectilinear:fov=100", "stereographic:fov=250", "fisheye:fov=200",
    "equisolid:fov=300", "orthographic:fov=170", "panorama:fov=180,height=1.2", "panorama:fov=360",
    "dome", "dome:compression=20,tilt=30,offset=0.3", "dome:compression=90", "equirect", "equirect:hfov=180,vfov=120",
    "cubemap", "cubemap:order=fbrlud", "nscreen:n=3,fov=60", "nscreen:n=4,fov=50", "vr:fov=100,k1=0.2,k2=0.05",
    "vr:eye=right,ipd=0.6,fov=80", "spherelens:fov=160", "ellipsoid:a=0.5,b=2,fov=150",
    "oblique:yaw=20,pitch=10,roll=5,d=2", "offaxis:tl=-1/-1/1,bl=-1/1/1,br=1/1/0.5,eye=0.2/0.1/-0.3",
]
SIZES = [(96, 48), (40, 60)]


def test_every_registered_model_is_covered():
    covered = {parse_model(s).name for s in SPECS}
    assert covered == set(model_names())


@pytest.mark.parametrize("spec", SPECS)
def test_spec_string_round_trip(spec):
    m = parse_model(spec)
    assert parse_model(m.spec()) == m


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("spec", SPECS)
def test_map_round_trip(spec, size):
    m = parse_model(spec)
    d, ok = perspective_map(m, size)
    assert np.all(np.isfinite(d)) and np.all(d[~ok] == 0)
    assert ok.any()
    np.testing.assert_allclose(np.linalg.norm(d[ok], axis=-1), 1.0, atol=1e-15)
    st_, ok2 = m.project(d, size)
    assert np.all(np.isfinite(st_))
    grid = pixel_centres(size)
    if m.name == "vr":  # project() maps into one eye's half
        half = grid[..., 0] >= 0.5 if m.params["eye"] == "right" else grid[..., 0] < 0.5
        ok = ok & half
    assert ok2[ok].all()
    assert np.abs(st_ - grid)[ok].max() <= ROUND_TRIP_F64


def test_unknown_names_and_keys_list_allowed():
    with pytest.raises(InputError, match=r"unknown model 'fishy' \(allowed: .*equirect.*universal"):
        parse_model("fishy:fov=3")
    with pytest.raises(InputError, match=r"unknown key 'zoom' for dome \(allowed: compression, tilt, offset, fov_type\)"):
        parse_model("dome:zoom=2")
    with pytest.raises(InputError, match="not a number"):
        parse_model("fisheye:fov=wide")
    with pytest.raises(InputError, match="three numbers"):
        parse_model("offaxis:eye=1/2")
    with pytest.raises(InputError, match="given twice"):
        parse_model("fisheye:fov=100,fov=120")
    assert parse_model("equidistant").name == "fisheye"  # alias


def test_equirect_is_eq31_and_ffmpeg_frame():
    m = parse_model("equirect")
    size = (16, 8)
    d, _ = perspective_map(m, size)
    g = pixel_centres(size)
    lam, phi = np.pi * (2 * g[..., 0] - 1), np.pi * g[..., 1]
    ref = np.stack([np.sin(lam) * np.sin(phi), -np.cos(phi), np.cos(lam) * np.sin(phi)], -1)
    assert np.abs(d - ref).max() < 1e-15 * 4
    # ffmpeg v360 equirect_to_xyz: phi = ((2i+1)/w - 1) pi, theta = ((2j+1)/h - 1) pi/2,
    # vec = (cos theta sin phi, sin theta, cos theta cos phi) with +y down, +z forward
    i, j = np.meshgrid(np.arange(16), np.arange(8))
    ph, th = ((2 * i + 1) / 16 - 1) * np.pi, ((2 * j + 1) / 8 - 1) * np.pi / 2
    ff = np.stack([np.cos(th) * np.sin(ph), np.sin(th), np.cos(th) * np.cos(ph)], -1)
    assert np.abs(d - ff).max() < 1e-15 * 4


def test_cubemap_matches_ffmpeg_c6x1_faces():
    # ffmpeg v360 cube_to_xyz, faces rludfb, no rotation, (uf, vf) in [-1, 1] (right, down)
    table = {"r": lambda u, v: (1, v, -u), "l": lambda u, v: (-1, v, u), "u": lambda u, v: (u, -1, v),
             "d": lambda u, v: (u, 1, -v), "f": lambda u, v: (u, v, 1), "b": lambda u, v: (-u, v, -1)}
    m = parse_model("cubemap")
    size = (6 * 8, 8)
    d, ok = perspective_map(m, size)
    assert ok.all()
    for face, c in enumerate("rludfb"):
        for j in range(8):
            for i in range(8):
                u, v = (2 * i + 1) / 8 - 1, (2 * j + 1) / 8 - 1
                ref = np.array(table[c](u, v), dtype=float)
                ref /= np.linalg.norm(ref)
                assert np.abs(d[j, face * 8 + i] - ref).max() < 1e-15 * 4, (c, i, j)


def test_dome_orientation_and_mask():
    m = parse_model("dome")
    d, ok = m.unproject(np.array([[0.5, 0.5], [0.5, 1.0], [1.0, 0.5], [0.5, 0.0], [0.02, 0.02]]), (100, 100))
    np.testing.assert_allclose(d[:4], [[0, -1, 0], [0, 0, 1], [1, 0, 0], [0, 0, -1]], atol=1e-15)
    assert ok.tolist() == [True, True, True, True, False]
    tilted = parse_model("dome:tilt=30")
    z, _ = tilted.unproject([0.5, 0.5], (100, 100))
    np.testing.assert_allclose(z, [0, -np.cos(np.radians(30)), np.sin(np.radians(30))], atol=1e-15)
    comp = parse_model("dome:compression=30")  # rim at 120 degrees from the zenith
    r, _ = comp.unproject([1.0, 0.5], (100, 100))
    assert np.degrees(np.arccos(-r[1])) == pytest.approx(120, abs=1e-12)
    cov = m.coverage(pixel_centres((64, 64)), (64, 64))
    dmap, okmap = perspective_map(m, (64, 64))
    band = (cov > 0.3) & (cov < 0.7)
    assert np.all(((cov > 0.5) == okmap) | band)
    assert cov[32, 32] == 1.0 and cov[0, 0] == 0.0


def test_dome_offset_moves_the_eye_forward():
    m = parse_model("dome:offset=0.5")
    # the zenith pixel sees the dome point (0, -1, 0) from the eye at (0, 0, 0.5)
    d, _ = m.unproject([0.5, 0.5], (64, 64))
    np.testing.assert_allclose(d, np.array([0, -1, -0.5]) / np.sqrt(1.25), atol=1e-15)


def test_panorama_is_eq29():
    m = parse_model("panorama:fov=200,height=1.5")
    d, _ = m.unproject([[0.75, 0.25]], (64, 32))
    fx, fy = np.radians(200) * 0.25, 1.5 * -0.25
    ref = np.array([np.sin(fx), fy, np.cos(fx)])
    np.testing.assert_allclose(d[0], ref / np.linalg.norm(ref), atol=1e-15)


def test_nscreen_screens_meet_edge_to_edge():
    m = parse_model("nscreen:n=3,fov=60")
    size = (300, 100)
    left_edge_of_1, _ = m.unproject([[1 / 3 + 1e-12, 0.5]], size)
    right_edge_of_0, _ = m.unproject([[1 / 3 - 1e-12, 0.5]], size)
    assert np.abs(left_edge_of_1 - right_edge_of_0).max() < 1e-9
    c, _ = m.unproject([[0.5, 0.5]], size)
    np.testing.assert_allclose(c[0], [0, 0, 1], atol=1e-15)
    r, _ = m.unproject([[5 / 6, 0.5]], size)  # centre of the right screen: 60 degrees to the right
    np.testing.assert_allclose(r[0], [np.sin(np.radians(60)), 0, np.cos(np.radians(60))], atol=1e-15)


def test_vr_lens_centres_and_distortion():
    m = parse_model("vr:fov=90,ipd=0.5,k1=0.3")
    d, _ = m.unproject([[0.25, 0.5], [0.75, 0.5]], (200, 100))
    np.testing.assert_allclose(d, [[0, 0, 1], [0, 0, 1]], atol=1e-15)
    # the top edge above the lens centre is at fov/2 whatever k1 (normalized distortion)
    top, _ = m.unproject([[0.25, 0.0]], (200, 100))
    assert np.degrees(np.arctan2(-top[0, 1], top[0, 2])) == pytest.approx(45, abs=1e-12)
    # halfway: f' = 0.5 -> f'' = 0.5 (1 + 0.3 * 0.25) / 1.3
    mid, _ = m.unproject([[0.25, 0.25]], (200, 100))
    assert -mid[0, 1] / mid[0, 2] == pytest.approx(0.5 * (1 + 0.3 * 0.25) / 1.3, abs=1e-14)


def test_sphere_lens_equals_orthographic_and_ellipsoid_with_unit_axes():
    size = (50, 40)
    a, _ = perspective_map("spherelens:fov=140", size)
    b, _ = perspective_map("orthographic:fov=140", size)
    c, _ = perspective_map("ellipsoid:a=1,b=1,fov=140", size)
    assert np.abs(a - b).max() < 1e-14 and np.abs(a - c).max() < 1e-14


def test_ellipsoid_satisfies_its_formula(rng):
    m = parse_model("ellipsoid:a=0.6,b=1.7,fov=120")
    v = rng.normal(size=(200, 3))
    v[:, 2] = np.abs(v[:, 2])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    st_, ok = m.project(v, (100, 100))
    d, ok2 = m.unproject(st_[ok], (100, 100))
    assert ok.sum() > 50 and ok2.all()
    np.testing.assert_allclose(d, v[ok], atol=1e-12)
    # [S]: x' = R a x / N; on the picture f = x' / (R c)
    a_, b_ = 0.6, 1.7
    x, y, z = v[ok].T
    n = np.sqrt(a_**2 * x**2 + b_**2 * y**2 + z**2)
    h = np.radians(60)
    c = a_ * np.sin(h) / np.sqrt(a_**2 * np.sin(h) ** 2 + np.cos(h) ** 2)
    np.testing.assert_allclose((2 * st_[ok, 0] - 1), a_ * x / n / c, atol=1e-12)


def test_oblique_plane_is_S_3_1_1():
    m = parse_model("oblique:yaw=25,pitch=-15,roll=40,d=2,fov=80")
    size = (64, 48)
    d, ok = perspective_map(m, size)
    from toolkit.projection.lenses import rotation_ypr

    r = rotation_ypr(25, -15, 40)
    l_, m_, n_ = r[:, 0], r[:, 1], r[:, 2]
    k = np.array([0.0, 0.0, 1.0])
    lam = 2 * (n_ @ k) / (d @ n_)
    xp = lam * (d @ l_) - 2 * (l_ @ k)
    yp = lam * (d @ m_) - 2 * (m_ @ k)  # the thesis' "- d c13" would be - 2 * l_[2] here
    g = pixel_centres(size)
    ext = 2 * np.tan(np.radians(40))
    np.testing.assert_allclose(xp, (2 * g[..., 0] - 1) * ext, atol=1e-12)
    np.testing.assert_allclose(yp, (2 * g[..., 1] - 1) * ext * 48 / 64, atol=1e-12)
    with pytest.raises(InputError, match="through the eye"):
        parse_model("oblique:pitch=90")


def test_offaxis_corners_and_tracking():
    spec = "offaxis:tl=-1/-1/2,bl=-1/1/2,br=1/1/2,eye=0.5/0/0"
    m = parse_model(spec)
    d, ok = m.unproject(np.array([[0, 0], [0, 1], [1, 1], [1, 0]], dtype=float), (10, 10))
    corners = np.array([[-1, -1, 2], [-1, 1, 2], [1, 1, 2], [1, -1, 2]], dtype=float) - [0.5, 0, 0]
    np.testing.assert_allclose(d, corners / np.linalg.norm(corners, axis=1, keepdims=True), atol=1e-15)
    moved = m.with_eye((0, 0, 1))
    c, _ = moved.unproject([0.5, 0.5], (10, 10))
    np.testing.assert_allclose(c, [0, 0, 1], atol=1e-15)
    with pytest.raises(InputError, match="lies in the screen plane"):
        parse_model("offaxis:eye=0/0/1")
    with pytest.raises(InputError, match="collinear"):
        parse_model("offaxis:tl=0/0/1,bl=1/0/1,br=2/0/1")


@settings(max_examples=100, deadline=None)
@given(spec=st.sampled_from(SPECS), x=st.floats(-1, 1), y=st.floats(-1, 1), z=st.floats(-1, 1))
def test_property_direction_round_trip(spec, x, y, z):
    m = parse_model(spec)
    v = np.array([x, y, z])
    if np.linalg.norm(v) < 1e-3:
        return
    v /= np.linalg.norm(v)
    st_, ok = m.project(v, (64, 48))
    assert np.all(np.isfinite(st_))
    if ok and (np.hypot(v[0], v[1]) > 1e-5 or v[2] > 0) and np.hypot(v[0], v[2]) > 1e-5:
        d, ok2 = m.unproject(st_, (64, 48))
        assert ok2
        # at the rim of a hemispherical lens (v_z -> 0, asin/sqrt at 1) the inverse loses half the digits
        tol = 1e-9 if abs(v[2]) > 1e-6 else 1e-9 + 3e-8
        assert np.abs(d - v).max() <= tol


# hypothesis over the parameter boxes of the parameterized non-universal models
PARAM_BOXES = {
    "dome": st.fixed_dictionaries({"compression": st.floats(-89, 90), "tilt": st.floats(-180, 180),
                                   "offset": st.floats(-0.95, 0.95)}),
    "ellipsoid": st.fixed_dictionaries({"a": st.floats(1e-6, 5), "b": st.floats(1e-6, 5), "fov": st.floats(1, 180)}),
    "oblique": st.fixed_dictionaries({"yaw": st.floats(-80, 80), "pitch": st.floats(-80, 80), "roll": st.floats(-180, 180),
                                      "d": st.floats(0.01, 100), "fov": st.floats(1, 170)}),
    "vr": st.fixed_dictionaries({"fov": st.floats(10, 170), "ipd": st.floats(0, 1), "k1": st.floats(-0.3, 0.5),
                                 "k2": st.floats(-0.05, 0.1)}),
    "panorama": st.fixed_dictionaries({"fov": st.floats(1, 360), "height": st.floats(0, 5)}),
    "equirect": st.fixed_dictionaries({"hfov": st.floats(1, 360), "vfov": st.floats(1, 180)}),
    "nscreen": st.fixed_dictionaries({"n": st.integers(1, 7), "fov": st.floats(5, 170)}),
}


@settings(max_examples=300, deadline=None)
@given(data=st.data(), name=st.sampled_from(sorted(PARAM_BOXES)), s=st.floats(0, 1), t=st.floats(0, 1))
def test_property_picture_round_trip_over_parameter_boxes(data, name, s, t):
    from toolkit.projection.spec import MODELS

    params = data.draw(PARAM_BOXES[name])
    m = MODELS[name](**params)
    size = (64, 48)
    if name == "vr":
        s = 0.4999 * s  # project() maps into the left half
    d, ok = m.unproject([s, t], size)
    assert np.all(np.isfinite(d))
    if not ok:
        return
    back, ok2 = m.project(d, size)
    assert ok2
    tol = ROUND_TRIP_F64
    if name == "dome" and abs(d[1] * np.cos(np.radians(params["tilt"])) - d[2] * np.sin(np.radians(params["tilt"]))) > 1 - 1e-6:
        tol = 1e-6  # the nadir ring of a 360-degree dome is multi-valued / ill-conditioned
    if name == "ellipsoid" and d[2] < 1e-6:
        tol = 1e-6  # the hemisphere rim
    if np.abs(back - [s, t]).max() > tol:
        # a multi-valued picture point (a 360-degree ring of screens, the seam of a full panorama):
        # another pixel showing the same direction
        d2, ok3 = m.unproject(back, size)
        assert ok3 and np.abs(d2 - d).max() <= 1e-9
