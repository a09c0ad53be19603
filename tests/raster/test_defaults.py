"""Frames stay identical when the defaults change (issue 14).

``vstk raster``, ``vstk render`` and the runtime use :data:`toolkit.raster.steps.DEFAULT_STEP` and
:data:`~toolkit.raster.steps.DEFAULT_TILE` without options. The default settings give the frame of the
same settings given explicitly, and the tile size (the default the benchmark may move) never changes a
frame: every tile size gives the same frame bit for bit, for every step, on the demo content (meshes,
lines, particles, textures, Phong) and on a two-sided triangle soup.
"""

import types

import numpy as np
import pytest

from toolkit.io.exr import read_exr
from toolkit.raster import steps as defaults

MAP = ("--map", "fisheye:fov=180", "--size", "96x64", "--eye", "0,0,1.2")


def _frame(run_cli, path, *extra):
    code, out, err = run_cli("raster", *MAP, "-o", path, *extra)
    assert code == 0, err
    ch = read_exr(path)
    return np.stack([ch[k] for k in "RGBAZ"], axis=-1)


def test_defaults_are_known_settings():
    assert defaults.DEFAULT_STEP in defaults.STEPS
    assert defaults.DEFAULT_TILE in (4, 8, 16)


@pytest.mark.gl
def test_cli_default_equals_explicit_and_ignores_default_tile(run_cli, tmp_path, monkeypatch):
    default = _frame(run_cli, tmp_path / "d.exr")
    explicit = _frame(run_cli, tmp_path / "e.exr", "--step", defaults.DEFAULT_STEP, "--tile", str(defaults.DEFAULT_TILE))
    np.testing.assert_array_equal(default, explicit)
    assert default[..., 3].max() > 0.5  # the demo is in view
    # the default tile moved (as a new benchmark may move it): the same frame (tile 4: the slow set)
    for tile in (16,):
        monkeypatch.setattr(defaults, "DEFAULT_TILE", tile)
        np.testing.assert_array_equal(_frame(run_cli, tmp_path / f"t{tile}.exr"), default)
    # the default step moved: the frame of that step, given explicitly
    monkeypatch.setattr(defaults, "DEFAULT_STEP", "pstep")
    np.testing.assert_array_equal(_frame(run_cli, tmp_path / "p.exr"),
                                  _frame(run_cli, tmp_path / "pe.exr", "--step", "pstep"))


def _soup(n, rng):
    from toolkit.bench.content_scenes import soup_arrays
    from toolkit.raster import Material, Mesh, Scene

    arr = soup_arrays(n, np.zeros(3), edge_m=0.25, seed=int(rng.integers(1 << 30)))
    return Scene(meshes=[Mesh(arr.vertices, arr.faces, colors=arr.colors)], materials=[Material()])


# 4-px tiles lost nearer fragments on 62 of 6144 pixels until 2026-12-17: a 4x4 workgroup has 16
# invocations and staged only the first 16 entries of a 24- or 32-entry chunk (raster.comp now stages
# every 16th entry in each)
TILES = [16, pytest.param(4, marks=pytest.mark.slow)]


@pytest.mark.gl
@pytest.mark.parametrize("tile", TILES)
# the default step in the default run; the others (13-28 s each on 2 cores) in the slow set
@pytest.mark.parametrize("step", [pytest.param("bstep", marks=pytest.mark.slow),
                                  pytest.param("pstep", marks=pytest.mark.slow), "gpstep"])
def test_tile_size_never_changes_the_frame(gl_ctx, rng, step, tile):
    from toolkit.projection import parse_model, perspective_map
    from toolkit.raster import Rasterizer
    from toolkit.raster.demo_scene import demo_scene

    dirs, valid = perspective_map(parse_model("fisheye:fov=180"), (96, 64))
    scenes = [(demo_scene(), np.array([0.0, 0.0, 1.2]), False), (_soup(3000, rng), np.zeros(3), False)]
    for scene, eye, cull in scenes:
        frames = {}
        for t in (tile, 8):
            with Rasterizer(gl_ctx, dirs, valid, tile=t) as r:
                res = r.render(scene, eye, step=step, cull_back=cull)
                frames[t] = (np.array(res.color), np.array(res.coverage), np.array(res.depth),
                             np.array(res.prim_id))
        assert frames[8][1].max() > 0.5
        for a, b in zip(frames[tile], frames[8]):
            np.testing.assert_array_equal(a, b)


@pytest.mark.gl
def test_runtime_and_rasterizer_use_the_defaults(gl_ctx):
    from toolkit.raster import Rasterizer
    from toolkit.runtime.frames import VenueRenderer

    dirs = np.zeros((16, 16, 3))
    dirs[..., 2] = 1.0
    with Rasterizer(gl_ctx, dirs, np.ones((16, 16), bool)) as r:
        assert r.tile == defaults.DEFAULT_TILE
    vr = VenueRenderer(gl_ctx, types.SimpleNamespace(projectors=[]), [], path="maps")
    assert (vr.step, vr.tile) == (defaults.DEFAULT_STEP, defaults.DEFAULT_TILE)


@pytest.mark.gl
def test_the_default_backend_gives_the_frame_of_that_backend_given_explicitly(run_cli, tmp_path, monkeypatch):
    """The benchmark may move DEFAULT_BACKEND (toolkit/raster/steps.py): `vstk raster` without --backend
    then gives that backend's frame, bit for bit, and the two backends' frames agree to float32 rounding
    (tests/raster/test_frag_raster.py)."""
    frames = {}
    for b in ("compute", "fragment"):
        monkeypatch.setattr(defaults, "DEFAULT_BACKEND", b)
        frames[b] = _frame(run_cli, tmp_path / f"d-{b}.exr")
        np.testing.assert_array_equal(frames[b], _frame(run_cli, tmp_path / f"e-{b}.exr", "--backend", b), err_msg=b)
    assert np.abs(frames["compute"][..., 3] - frames["fragment"][..., 3]).max() <= 2e-6
    assert frames["fragment"][..., 3].max() > 0.5
