"""GLSL twins vs the float64 numpy reference: every model, float32 within 2e-6 rad where valid."""

import numpy as np
import pytest

from tolerances import GLSL_PARITY_RAD
from toolkit.projection import model_names, parse_model, perspective_map
from toolkit.projection.gl import MODEL_IDS, gl_params, gl_perspective_map

pytestmark = pytest.mark.gl

SPECS = [
    "universal:fov=270,k=0.32,l=0.62,s=0.86", "universal:fov=200,k=1e-4,l=0.3,s=0.9", "universal:fov=200,k=-1e-8",
    "universal:fov=225,k=-0.8,l=0.5,s=0.8", "universal:fov=300,k=0,l=0,s=0.85", "rectilinear:fov=170",
    "rectilinear:fov=60,fov_type=vertical", "stereographic:fov=250,fov_type=diagonal", "fisheye:fov=360",
    "equisolid:fov=300", "orthographic:fov=180", "panorama:fov=180,height=1.2", "panorama:fov=360", "dome",
    "dome:compression=20,tilt=30,offset=0.3", "equirect", "equirect:hfov=200,vfov=100", "cubemap",
    "cubemap:order=fbrlud", "nscreen:n=3,fov=60", "vr:fov=100,k1=0.2,k2=0.05,ipd=0.6", "spherelens:fov=160",
    "ellipsoid:a=0.5,b=2,fov=150", "ellipsoid:a=1e-9,b=2e-9", "oblique:yaw=20,pitch=10,roll=5,d=2",
    "offaxis:tl=-1/-1/1,bl=-1/1/1,br=1/1/0.5,eye=0.2/0.1/-0.3",
]


def _angles(a, b):
    b = b.astype(np.float64)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def test_every_model_has_a_glsl_twin():
    assert set(model_names()) <= set(MODEL_IDS)
    assert {parse_model(s).name for s in SPECS} == set(model_names())


@pytest.mark.parametrize("size", [(160, 100), (64, 96)])
@pytest.mark.parametrize("spec", SPECS)
def test_glsl_matches_numpy(gl_ctx, spec, size):
    ref, ok = perspective_map(spec, size)
    got, gok = gl_perspective_map(gl_ctx, spec, size)
    assert got.dtype == np.float32 and got.shape == ref.shape
    assert np.all(np.isfinite(got)) and np.all(got[~gok] == 0)
    # validity may differ only on a boundary pixel where float32 rounding decides
    assert np.mean(ok != gok) <= 0.002
    both = ok & gok
    assert both.any()
    assert _angles(ref[both], got[both]).max() <= GLSL_PARITY_RAD


@pytest.mark.parametrize("spec", SPECS)
def test_specialized_program_matches_numpy(gl_ctx, spec, monkeypatch):
    """The program compiled for the model and its parameters (big maps) keeps the 2e-6 rad parity."""
    import toolkit.projection.gl as glmod

    size = (161, 100)  # 161: the last quad of a row is partial
    monkeypatch.setattr(glmod, "SPECIALIZE_PIXELS", 0)
    ref, ok = perspective_map(spec, size)
    got, gok = gl_perspective_map(gl_ctx, spec, size)
    assert any(k[2] for k in glmod._PROGRAMS), "no specialized program was compiled"
    assert got.dtype == np.float32 and got.shape == ref.shape and gok.shape == ok.shape
    assert np.all(np.isfinite(got)) and np.all(got[~gok] == 0)
    assert np.mean(ok != gok) <= 0.002
    both = ok & gok
    assert _angles(ref[both], got[both]).max() <= GLSL_PARITY_RAD


@pytest.mark.parametrize("width", [1, 2, 3, 5, 8])
def test_validity_bytes_of_narrow_maps(gl_ctx, width):
    """Four pixels per invocation, one validity byte each: partial quads keep their own bytes."""
    spec = "dome:compression=-30"  # invalid corners: the mask is not all True
    ref, ok = perspective_map(spec, (width, 7))
    got, gok = gl_perspective_map(gl_ctx, spec, (width, 7))
    assert gok.dtype == np.bool_ and gok.shape == (7, width) and gok.flags.c_contiguous
    assert np.array_equal(gok, ok)
    assert np.all(got[~gok] == 0) and np.all(np.abs(np.linalg.norm(got[gok], axis=-1) - 1) < 1e-6)


def test_specialized_programs_are_cached_and_bounded(gl_ctx, monkeypatch):
    import toolkit.projection.gl as glmod

    monkeypatch.setattr(glmod, "SPECIALIZE_PIXELS", 0)
    monkeypatch.setattr(glmod, "SPECIALIZED_CACHE", 3)
    for fov in (100, 110, 120, 130, 100):
        gl_perspective_map(gl_ctx, f"fisheye:fov={fov}", (8, 8))
    special = [k for k in glmod._PROGRAMS if k[2]]
    assert len(special) == 3
    n = len(glmod._PROGRAMS)
    gl_perspective_map(gl_ctx, "fisheye:fov=100", (8, 8))  # cached: nothing compiled or dropped
    assert len(glmod._PROGRAMS) == n and list(glmod._PROGRAMS)[-1] in special


def test_chunked_dispatch_matches_single(gl_ctx, monkeypatch):
    import toolkit.projection.gl as glmod

    a, oka = gl_perspective_map(gl_ctx, "fisheye:fov=200", (37, 29))
    monkeypatch.setattr(glmod, "CHUNK_PIXELS", 37 * 3)  # 3 rows per dispatch, a partial last chunk
    b, okb = gl_perspective_map(gl_ctx, "fisheye:fov=200", (37, 29))
    assert np.array_equal(a, b) and np.array_equal(oka, okb)


def test_params_are_float32_4x4():
    mid, p = gl_params("dome:tilt=10", (100, 100))
    assert mid == MODEL_IDS["dome"] and p.shape == (4, 4) and p.dtype == np.float32


#: GLSL project vs numpy project, picture units (float32 st carries ~6e-8 of rounding)
GLSL_PROJECT_ST = 1e-6


@pytest.mark.parametrize("spec", SPECS)
def test_glsl_project_matches_numpy(gl_ctx, spec, rng):
    from toolkit.projection.gl import gl_project

    v = rng.normal(size=(4000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    m = parse_model(spec)
    size = (160, 100)
    st, ok = m.project(v, size)
    got, gok = gl_project(gl_ctx, m, v, size)
    assert got.dtype == np.float32 and np.all(np.isfinite(got)) and np.all(got[~gok] == 0)
    assert np.sum(ok != gok) <= 4  # only where float32 rounding decides an edge
    both = ok & gok
    assert both.sum() > 200
    assert np.abs(st[both] - got[both]).max() <= GLSL_PROJECT_ST


def test_glsl_project_round_trips_the_glsl_map(gl_ctx):
    from toolkit.projection.gl import gl_project

    size = (96, 64)
    d, ok = gl_perspective_map(gl_ctx, "universal:fov=250,k=0.2,l=0.7,s=0.9", size)
    st, ok2 = gl_project(gl_ctx, "universal:fov=250,k=0.2,l=0.7,s=0.9", d, size)
    from toolkit.projection import pixel_centres

    assert ok2[ok].all()
    assert np.abs(st - pixel_centres(size))[ok].max() < 2e-6


def _random_specs(rng, n):
    from toolkit.projection.universal import fov_max_deg

    u = rng.uniform
    out = []
    for _ in range(n):
        k = float(rng.choice([u(-1, 1), 0.0, 1e-6, -1e-6, 1.0, -1.0, 0.5, -0.5]))
        hi = min(360.0, fov_max_deg(k) * (0.99 if k >= 0.5 else 1.0))
        ft = rng.choice(["horizontal", "vertical", "diagonal", "horizontal4x3"])
        out += [f"universal:fov={u(10, hi)},k={k},l={rng.choice([0, 1, u(0, 1)])},s={u(0.8, 1)},fov_type={ft}",
                f"dome:compression={u(-80, 90)},tilt={u(-180, 180)},offset={u(-0.9, 0.9)}",
                f"vr:fov={u(20, 170)},ipd={u(0, 1)},k1={u(-0.3, 0.5)},k2={u(-0.05, 0.1)}",
                f"oblique:yaw={u(-80, 80)},pitch={u(-80, 80)},roll={u(-180, 180)},d={u(0.1, 10)},fov={u(10, 170)}",
                f"spherelens:fov={u(10, 180)},fov_type={ft}",
                f"ellipsoid:a={u(0.01, 3)},b={u(0.01, 3)},fov={u(10, 180)},fov_type={ft}",
                f"equirect:hfov={u(10, 360)},vfov={u(10, 180)}", f"nscreen:n={rng.integers(1, 7)},fov={u(10, 120)}"]
        w, h, z = u(0.5, 2), u(0.5, 2), u(0.5, 2)
        out.append(f"offaxis:tl={-w}/{-h}/{z},bl={-w}/{h}/{z + u(-0.3, 0.3)},br={w}/{h}/{z},"
                   f"eye={u(-.3, .3)}/{u(-.3, .3)}/{u(-.3, .3)}")
    return out


def test_glsl_parity_over_random_parameters(gl_ctx):
    from toolkit.projection.gl import gl_project

    rng = np.random.default_rng(1214)
    for spec in _random_specs(rng, 4):
        m = parse_model(spec)
        size = (int(rng.integers(40, 120)), int(rng.integers(40, 120)))
        ref, ok = perspective_map(m, size)
        got, gok = gl_perspective_map(gl_ctx, m, size)
        assert np.mean(ok != gok) <= 0.002, spec
        both = ok & gok
        if both.any():
            assert _angles(ref[both], got[both]).max() <= GLSL_PARITY_RAD, spec
        v = rng.normal(size=(1000, 3))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        st, o1 = m.project(v, size)
        gst, o2 = gl_project(gl_ctx, m, v, size)
        assert np.sum(o1 != o2) <= 4, spec
        if (o1 & o2).any():
            assert np.abs(st - gst)[o1 & o2].max() <= GLSL_PROJECT_ST, spec
