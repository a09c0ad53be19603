"""GL world-position bake vs the ray-cast bake of the same meshes: within 1 mm on 99.9 % of hits."""

import numpy as np
import pytest

from tolerances import BAKE_GL_VS_RAYCAST_M
from toolkit.bake.gl import clip_from_world, gl_bake_projector
from toolkit.bake.passes import bake_projector
from toolkit.errors import InputError


def _no_distortion(d):
    d["effects"] = sorted(set(d.get("effects", [])) - {"lens_distortion"})


@pytest.mark.gl
@pytest.mark.parametrize("name", ["cave", "panorama", "room-mapping"])
def test_gl_world_position_matches_ray_cast(gl_ctx, small_venue, name):
    venue, _ = small_venue(name, edit=_no_distortion)
    for p in venue.projectors:
        wp, hit, sid, front = gl_bake_projector(gl_ctx, venue, p)
        rc = bake_projector(venue, p, geometry="mesh")
        assert (hit != rc.hit).mean() < 1e-3  # coverage differs only on silhouette pixels
        both = hit & rc.hit
        err = np.linalg.norm(wp[both] - rc.world_position[both], axis=-1)
        assert np.mean(err < BAKE_GL_VS_RAYCAST_M) >= 0.999, (p.name, err.max())
        assert (sid[both] == rc.surface_id[both]).mean() >= 0.999
        assert front[both].mean() > 0.999  # the lit side faces the projector (silhouette pixels aside)


def test_clip_matrix_puts_pixel_centres_where_the_rays_go(rng):
    k = np.array([[120.0, 0.0, 70.0], [0.0, 120.0, 30.0], [0.0, 0.0, 1.0]])
    m = clip_from_world(k, (160, 90), np.eye(4), near=0.1, far=100.0)
    pts = np.c_[rng.uniform(-1, 1, (50, 2)), rng.uniform(1, 10, 50)]
    clip = np.c_[pts, np.ones(50)] @ m.T
    ndc = clip[:, :3] / clip[:, 3:]
    u = k[0, 0] * pts[:, 0] / pts[:, 2] + k[0, 2]
    v = k[1, 1] * pts[:, 1] / pts[:, 2] + k[1, 2]
    np.testing.assert_allclose(ndc[:, 0], 2 * u / 160 - 1, atol=1e-12)
    np.testing.assert_allclose(ndc[:, 1], 1 - 2 * v / 90, atol=1e-12)
    assert (np.abs(ndc[:, 2]) < 1).all()


@pytest.mark.gl
def test_gl_bake_refuses_mirrors_and_distortion(gl_ctx, small_venue):
    venue, _ = small_venue("mirror-dome")
    with pytest.raises(InputError, match="cannot bounce"):
        gl_bake_projector(gl_ctx, venue, venue.projectors[0])
    fish, _ = small_venue("fisheye-dome")
    with pytest.raises(InputError, match="pinhole"):
        gl_bake_projector(gl_ctx, fish, fish.projectors[0])
