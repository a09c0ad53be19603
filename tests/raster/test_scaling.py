"""Cost follows covered pixels: time(100k triangles) / time(1k triangles) <= 15 on a 1280x720 fisheye."""

import time

import numpy as np
import pytest

import raster_helpers as rh
from toolkit.raster import Mesh, Scene
from toolkit.raster.gl_raster import Rasterizer

pytestmark = [pytest.mark.gl, pytest.mark.slow]


def _sphere(ntri, rad=10.0, c=(0.5, 0.3, 0.2)):
    nu = int(np.sqrt(ntri / 4))
    nv = max(2, int(round(ntri / (4 * nu))))
    th, ph = np.linspace(0, np.pi, nv + 1), np.linspace(0, 2 * np.pi, 2 * nu + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    V = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3) * rad + c
    idx = np.arange((nv + 1) * (2 * nu + 1)).reshape(nv + 1, 2 * nu + 1)
    a, b, cc, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    F = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, cc], -1).reshape(-1, 3)])
    return Scene(meshes=[Mesh(V, F, colors=np.random.default_rng(0).random((len(V), 3)))])


@pytest.mark.parametrize("step,hsr", [("pstep", "depth"), ("gpstep", "front-to-back")])
def test_time_ratio_100k_over_1k(gl_ctx, step, hsr, capsys):
    d, v = rh.MapMaker(rh.fisheye_dirs, (1280, 720), fov_deg=180.0).map()
    times = {}
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        for n in (1000, 100000):
            sc = _sphere(n)
            r.render(sc, np.zeros(3), step, hsr, readback=False)
            best = np.inf
            for _ in range(3):
                t0 = time.perf_counter()
                r.render(sc, np.zeros(3), step, hsr, readback=False)
                best = min(best, time.perf_counter() - t0)
            times[n] = best
    with capsys.disabled():
        print(f"\n[raster] 1280x720 {step}/{hsr}: 1k {1e3 * times[1000]:.0f} ms, 100k {1e3 * times[100000]:.0f} ms")
    assert times[100000] / times[1000] <= 15.0
