"""Lighting, bump mapping and texture sampling (numpy), and their GLSL twins through the rasterizer."""

import numpy as np
import pytest

from toolkit.raster import Light, Material, Mesh, Scene, rasterize_reference
from toolkit.shading import bump_normal, shade
from toolkit.shading.textures import sample_bilinear, texture_gradient

N_UP = np.array([[0.0, 0.0, 1.0]])
P0 = np.array([[0.0, 0.0, 0.0]])


def test_lambert_cosine_law_per_channel():
    m = Material(shading="phong", reflection="lambert", ka=(0, 0, 0), kd=(1.0, 0.5, 0.25))
    for deg in (0, 30, 60, 89):
        th = np.radians(deg)
        li = Light("directional", direction=(-np.sin(th), 0, -np.cos(th)), color=(1, 1, 1))
        c = shade(np.ones((1, 3)), N_UP, P0, np.array([0, 0, 5.0]), m, [li], (0, 0, 0))
        np.testing.assert_allclose(c[0], np.array([1.0, 0.5, 0.25]) * np.cos(th), atol=1e-12)
    li = Light("directional", direction=(0, 0, 1), color=(1, 1, 1))  # from below: clamped
    # viewer above, light from below: N.L < 0 is clamped
    assert shade(np.ones((1, 3)), N_UP, P0, np.array([0, 0, 5.0]), m, [li], (0, 0, 0)).max() == 0.0


def test_phong_and_blinn_specular_peaks():
    eye = np.array([1.0, 0.0, 1.0])  # view at 45 degrees
    li = Light("point", position=(-3.0, 0.0, 3.0), color=(1, 1, 1))  # mirror direction of the view
    for refl in ("phong", "blinn"):
        m = Material(shading="phong", reflection=refl, ka=(0, 0, 0), kd=(0, 0, 0), ks=(1, 1, 1), shininess=50)
        c = shade(np.ones((1, 3)), N_UP, P0, eye, m, [li], (0, 0, 0))
        np.testing.assert_allclose(c[0], 1.0, atol=1e-12)  # R.V = 1 and N.H = 1 at the mirror angle
    # off the mirror angle Blinn-Phong falls off more slowly than Phong for the same exponent
    eye2 = np.array([1.0, 0.0, 2.0])
    vals = {}
    for refl in ("phong", "blinn"):
        m = Material(shading="phong", reflection=refl, ka=(0, 0, 0), kd=(0, 0, 0), ks=(1, 1, 1), shininess=20)
        vals[refl] = shade(np.ones((1, 3)), N_UP, P0, eye2, m, [li], (0, 0, 0))[0, 0]
    assert 0 < vals["phong"] < vals["blinn"] < 1


def test_ambient_spot_and_two_sided():
    m = Material(shading="phong", reflection="lambert", ka=(0.5, 0.5, 0.5), kd=(1, 1, 1))
    spot = Light("spot", position=(0, 0, 2.0), direction=(0, 0, -1), inner_deg=10, outer_deg=20)
    pts = np.array([[0.0, 0, 0], [2 * np.tan(np.radians(15)), 0, 0], [2.0, 0, 0]])
    c = shade(np.ones((3, 3)), np.repeat(N_UP, 3, 0), pts, np.array([0, 0, 3.0]), m, [spot], (0.2, 0.2, 0.2))
    assert c[0, 0] == pytest.approx(0.1 + 1.0)
    assert 0.1 < c[1, 0] < 0.1 + 0.99
    assert c[2, 0] == pytest.approx(0.1)
    # a normal facing away from the viewer is flipped (two-sided)
    d = shade(np.ones((1, 3)), -N_UP, P0, np.array([0, 0, 3.0]), m, [spot], (0, 0, 0))
    assert d[0, 0] == pytest.approx(1.0)


def test_bump_normal():
    n = np.array([[0.0, 0.0, 2.0]])
    pu, pv = np.array([[1.0, 0, 0]]), np.array([[0, 2.0, 0]])
    np.testing.assert_array_equal(bump_normal(n, pu, pv, np.zeros(1), np.zeros(1)), n)
    # rising height along u tilts the normal towards -u
    nb = bump_normal(n, pu, pv, np.array([0.5]), np.zeros(1))
    assert nb[0, 0] < 0 and nb[0, 1] == 0
    np.testing.assert_allclose(nb[0], [-0.5 * 2 * 2 / 2, 0, 2.0])  # F_u (N x P_v) / |N| = 0.5 * (-4, 0, 0) / 2


def test_texture_sampling_and_gradient():
    tex = np.arange(12, dtype=np.float64).reshape(3, 4)
    # texel centres: u = (i + 0.5) / 4, v = 1 - (j + 0.5) / 3
    uv = np.array([[(1 + 0.5) / 4, 1 - (2 + 0.5) / 3]])
    assert sample_bilinear(tex, uv)[0] == pytest.approx(tex[2, 1])
    mid = np.array([[(1 + 1.0) / 4, 1 - (0 + 0.5) / 3]])
    assert sample_bilinear(tex, mid)[0] == pytest.approx(0.5 * (tex[0, 1] + tex[0, 2]))
    assert sample_bilinear(tex, uv + 1.0)[0] == pytest.approx(tex[2, 1])  # repeat
    ramp = np.tile(np.arange(8.0), (4, 1)) / 8.0  # F = u (per texel 1/8)
    fu, fv = texture_gradient(ramp, np.array([[0.5, 0.5]]))
    assert fu[0] == pytest.approx(1.0) and fv[0] == pytest.approx(0.0)


@pytest.mark.gl
@pytest.mark.parametrize("refl", ["lambert", "phong", "blinn"])
def test_glsl_lighting_matches_numpy(gl_ctx, refl):
    """Phong shading (per pixel, GLSL shade.comp) against the numpy twin through both rasterizers."""
    import raster_helpers as rh
    from toolkit.raster.gl_raster import Rasterizer

    d, v = rh.MapMaker(rh.rectilinear_dirs, (48, 36), fov_deg=90.0).map()
    V = np.array([[3.0, -3, -2], [3.0, 3, -2], [4.0, 0, 2.5]])
    mat = Material(color=(0.8, 0.6, 0.4), shading="phong", reflection=refl, ks=(0.5, 0.5, 0.5), shininess=12,
                   ka=(0.3, 0.3, 0.3))
    lights = [Light("point", position=(0.5, 1.0, 1.0), color=(1, 0.9, 0.8)),
              Light("directional", direction=(1, 0, -0.3), color=(0.2, 0.2, 0.3)),
              Light("spot", position=(0, 0, 0.5), direction=(1, 0, -0.2), inner_deg=10, outer_deg=25)]
    sc = Scene(meshes=[Mesh(V, [[0, 1, 2]], normals=np.array([[-1, 0.2, 0.1], [-1, -0.2, 0], [-1, 0, 0.3]]))],
               materials=[mat], lights=lights, ambient=(0.1, 0.1, 0.1))
    eye = np.zeros(3)
    ref = rasterize_reference(sc, d, v, eye, hsr="depth")
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        g = r.render(sc, eye, "pstep", "depth")
    inner = ref.coverage == 1
    assert inner.sum() > 200
    np.testing.assert_allclose(g.color[inner], ref.color[inner], atol=2e-4)
