"""``vstk raster``: outputs, timings and one-line errors."""

import json

import numpy as np
import pytest

from toolkit.gl import renderer_string
from toolkit.io.exr import read_exr, write_exr
from toolkit.io.images import read_image


@pytest.mark.gl
def test_raster_png_exr_and_timings(run_cli, tmp_path, gl_ctx):
    png, exr, tj = tmp_path / "dome.png", tmp_path / "dome.exr", tmp_path / "t.json"
    code, out, err = run_cli("raster", "--map", "fisheye:fov=180", "--size", "64x64", "--scene", "builtin:demo",
                             "--eye", "0,0,1.2", "-o", png, "--repeat", "2", "--timings", tj)
    assert code == 0, err
    assert "wrote" in out and png.is_file()
    img = read_image(png)
    assert img.shape == (64, 64, 3) and img.max() > 0.2
    t = json.loads(tj.read_text())
    assert len(t["frame_ms"]) == 2 and t["triangles"] > 1000 and t["pixels"] == 64 * 64
    # the renderer of the context the command drew with, named as renderer_string names it
    assert t["renderer"] == renderer_string(gl_ctx)
    _exr_output(run_cli, exr, "depth")


def _exr_output(run_cli, exr, hsr):
    code, out, err = run_cli("raster", "--map", "fisheye:fov=180", "--size", "64x64", "--eye", "0,0,1.2",
                             "--step", "gpstep", "--hsr", hsr, "-o", exr)
    assert code == 0, err
    ch = read_exr(exr)
    assert set("RGBAZ") <= set(ch)
    assert ch["A"].max() == pytest.approx(1.0, abs=1e-6) and ch["Z"].max() > 1.0


@pytest.mark.gl
@pytest.mark.slow  # the front-to-back program takes minutes to compile on llvmpipe (292 s in the baseline run)
def test_raster_exr_front_to_back(run_cli, tmp_path, gl_ctx):
    _exr_output(run_cli, tmp_path / "dome.exr", "front-to-back")


def test_raster_from_exr_map_with_reference(run_cli, tmp_path):
    # a tiny map EXR (R, G, B = direction, A = valid) looking up
    h, w = 8, 8
    d = np.zeros((h, w, 3), np.float32)
    d[...] = np.array([0.1, 0.05, 1.0]) / np.linalg.norm([0.1, 0.05, 1.0])  # near the zenith, off the pole vertex
    write_exr(tmp_path / "map.exr", {"R": d[..., 0], "G": d[..., 1], "B": d[..., 2], "A": np.ones((h, w), np.float32)})
    code, out, err = run_cli("raster", "--map", tmp_path / "map.exr", "--eye", "0,0,1.2", "--reference",
                             "-o", tmp_path / "o.exr")
    assert code == 0, err
    ch = read_exr(tmp_path / "o.exr")
    np.testing.assert_allclose(ch["A"], 1.0)  # the demo's dome is overhead (a constant map: aliased)
    assert 9.0 < ch["Z"].min() < 12.0


@pytest.mark.parametrize("args,msg", [
    (["--map", "fisheye:fov=180", "--size", "8x8", "--step", "nope"], "step 'nope'"),
    (["--map", "fisheye:fov=180", "--size", "8x8", "--eye", "1,2"], "--eye"),
    (["--map", "fisheye:fov=180"], "needs --size"),
    (["--map", "fisheye:fov=180", "--size", "8x8", "--scene", "missing.json"], "no such scene"),
    (["--map", "fisheye:fov=180", "--size", "8x8", "--scene", "builtin:nope"], "builtin:demo"),
    (["--map", "fisheye:fov=180", "--size", "8x8", "--corners", "max"], "corners 'max' (allowed: overlap, min)"),
])
def test_raster_user_errors(run_cli, tmp_path, args, msg):
    code, out, err = run_cli("raster", *args, "-o", tmp_path / "x.png")
    assert code == 2
    assert msg in err and "Traceback" not in err


def test_raster_corner_models(run_cli, tmp_path):
    """--corners min and overlap differ at the demo's silhouette corners only, and the EXR says which.
    Through the float64 reference (no shader compiles in the default run: the GL path's corner models
    are checked against it in tests/raster/test_corners.py)."""
    cov = {}
    for model in ("min", "overlap"):
        out = tmp_path / f"{model}.exr"
        code, _, err = run_cli("raster", "--map", "fisheye:fov=180", "--size", "64x64", "--eye", "0,0,1.2",
                               "--corners", model, "--reference", "-o", out)
        assert code == 0, err
        import OpenEXR

        assert OpenEXR.File(str(out)).header()["vstk.corners"] == model
        cov[model] = read_exr(out)["A"]
    differ = np.abs(cov["min"] - cov["overlap"]) > 1e-6
    assert 0 < differ.sum() < 0.05 * differ.size
    assert np.all(cov["overlap"][differ] <= cov["min"][differ] + 1e-6)  # the minimum is the upper bound


@pytest.mark.gl
def test_raster_supersample_gl_matches_reference_and_rejects_bad_values(run_cli, tmp_path):
    args = ("raster", "--map", "fisheye:fov=180", "--size", "32x32", "--eye", "0,0,1.2", "--supersample", "2")
    code, out, err = run_cli(*args, "-o", tmp_path / "g.exr", "--timings", tmp_path / "t.json")
    assert code == 0, err
    code, out, err = run_cli(*args, "--reference", "-o", tmp_path / "r.exr")
    assert code == 0, err
    g, r = read_exr(tmp_path / "g.exr"), read_exr(tmp_path / "r.exr")
    assert g["A"].shape == (32, 32)
    assert np.percentile(np.abs(g["A"] - r["A"]), 99) <= 1e-3 and 0 < g["A"].mean() < 1
    assert json.loads((tmp_path / "t.json").read_text())["supersample"] == 2
    code, out, err = run_cli(*args[:-1], "7", "-o", tmp_path / "x.png")
    assert code == 2 and "--supersample 7" in err and "allowed" in err


def test_raster_cull_modes(run_cli, tmp_path):
    """--cull on a closed mesh (a sphere in a PLY file): seen from outside, auto (the default) draws its
    front faces only, as back does, none every face, and every wholly covered pixel is the same; from
    inside, auto culls nothing. A bad value is a one-line error. Through the float64 reference (no
    shader compiles in a fresh process)."""
    import OpenEXR
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    m.apply_translation((3.0, 0.0, 0.5))
    m.export(tmp_path / "sphere.ply")
    got = {}
    for eye in ("0,0,0", "3,0,0.5"):
        for mode in ("none", "auto", "back"):
            out = tmp_path / f"{mode}.exr"
            code, _, err = run_cli("raster", "--map", "equirect", "--size", "96x48", "--eye", eye,
                                   "--scene", tmp_path / "sphere.ply", "--cull", mode, "--reference", "-o", out,
                                   "--timings", tmp_path / f"{mode}.json")
            assert code == 0, err
            assert OpenEXR.File(str(out)).header()["vstk.cull"] == mode
            got[eye, mode] = (read_exr(out), json.loads((tmp_path / f"{mode}.json").read_text())["primitives"])
    n = {k: v[1] for k, v in got.items()}
    assert n["0,0,0", "auto"] == n["0,0,0", "back"] < 0.6 * n["0,0,0", "none"]
    assert n["3,0,0.5", "auto"] == n["3,0,0.5", "none"] == len(m.faces) and n["3,0,0.5", "back"] == 0
    a, b = got["0,0,0", "auto"][0], got["0,0,0", "none"][0]
    full = (a["A"] >= 1.0) & (b["A"] >= 1.0)
    assert full.sum() > 50
    for ch in "RGBZ":
        np.testing.assert_array_equal(a[ch][full], b[ch][full])
    code, _, err = run_cli("raster", "--map", "fisheye:fov=180", "--size", "8x8", "--cull", "front", "-o",
                           tmp_path / "x.png")
    assert code != 0 and "--cull 'front' (allowed: auto, back, none)" in err and len(err.strip().splitlines()) == 1
