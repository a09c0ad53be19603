"""Full-size maps for the benchmark job (``-m slow``): every model at 1920x1080 and 4096x4096."""

import numpy as np
import pytest

from toolkit.projection import perspective_map

SPECS = ["universal:fov=270,k=0.32,l=0.62,s=0.86", "rectilinear:fov=90", "fisheye:fov=180", "panorama:fov=180",
         "dome:tilt=30", "equirect", "cubemap", "nscreen:n=3,fov=60", "vr:k1=0.2", "spherelens", "ellipsoid:a=0.5",
         "oblique:yaw=20", "offaxis"]


@pytest.mark.slow
@pytest.mark.parametrize("size", [(1920, 1080), (4096, 4096)])
@pytest.mark.parametrize("spec", SPECS)
def test_big_numpy_map(spec, size):
    d, ok = perspective_map(spec, size, dtype=np.float32)
    assert d.shape == (size[1], size[0], 3) and ok.any()
    assert np.isfinite(d).all()


@pytest.mark.slow
@pytest.mark.gl
@pytest.mark.parametrize("size", [(1920, 1080), (4096, 4096)])
@pytest.mark.parametrize("spec", SPECS)
def test_big_gl_map(gl_ctx, spec, size):
    from toolkit.projection.gl import gl_perspective_map

    d, ok = gl_perspective_map(gl_ctx, spec, size)
    assert d.shape == (size[1], size[0], 3) and ok.any()
    assert np.isfinite(d).all()
