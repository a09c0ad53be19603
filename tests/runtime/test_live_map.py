"""The live path on the GPU: the viewer map made by ViewerMapPass feeds the rasterizer directly."""

import numpy as np
import pytest

from toolkit.maps.gl_pass import ViewerMapPass
from toolkit.maps.viewer import viewer_map
from toolkit.raster import Rasterizer, load_scene

pytestmark = pytest.mark.gl


def _dome_points(w=96, h=64, radius=3.0):
    """World positions on a hemisphere dome of ``radius`` around the origin, as a projector bake would."""
    az = (np.arange(w) + 0.5) / w * 2 * np.pi
    el = (np.arange(h) + 0.5) / h * np.radians(85)
    A, E = np.meshgrid(az, el)
    p = radius * np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], axis=-1)
    valid = np.ones((h, w), bool)
    valid[:, :5] = False  # a masked band
    return p, valid, -p / radius  # normals face the centre


def test_viewer_map_texture_feeds_the_rasterizer_like_the_cpu_map(gl_ctx):
    p, valid, normals = _dome_points()
    scene = load_scene("builtin:demo")
    with ViewerMapPass(gl_ctx, p, valid, normals=normals) as vp, Rasterizer(gl_ctx, *viewer_map(p, valid, np.zeros(3), normals=normals)) as r:
        for eye in (np.array([0.0, 0.0, 1.2]), np.array([0.4, -0.3, 1.0])):
            vp.update(eye)
            t = r.set_map_texture(vp.map_texture)
            assert set(t) == {"upload", "gpu"} and r.dirs is None
            gpu = r.render(scene, eye, "pstep", "depth")
            d, ok = viewer_map(p, valid, eye, normals=normals)
            r_cpu = Rasterizer(gl_ctx, d, ok)
            cpu = r_cpu.render(scene, eye, "pstep", "depth")
            r_cpu.release()
            assert cpu.coverage.sum() > 50
            # the GPU map is float32 from float32 positions: a pixel centre may sit on an edge
            dc = np.abs(gpu.coverage - cpu.coverage)
            assert np.percentile(dc, 99.5) <= 1e-3 and (dc > 0.05).mean() <= 0.003
    with Rasterizer(gl_ctx, p[..., :3] / 3.0, valid, supersample=2) as rs, ViewerMapPass(gl_ctx, p, valid) as vp:
        with pytest.raises(Exception, match="supersample"):
            rs.set_map_texture(vp.map_texture)
    with Rasterizer(gl_ctx, p[:-1] / 3.0, valid[:-1]) as r2, ViewerMapPass(gl_ctx, p, valid) as vp:
        with pytest.raises(Exception, match="expected 96x63"):
            r2.set_map_texture(vp.map_texture)
