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
