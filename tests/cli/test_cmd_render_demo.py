"""vstk render and vstk demo through the CLI: outputs where they say, one-line errors otherwise."""

import json
from pathlib import Path

import numpy as np

VENUES = Path(__file__).parents[2] / "venues"


def test_render_writes_one_frame_per_projector(run_cli, tmp_path, gl_ctx):
    code, out, err = run_cli("render", VENUES / "room-mapping.yaml", "-o", tmp_path, "--scale", "0.1", "--bits", "16")
    assert code == 0, err
    from toolkit.io import read_exr, read_image

    for name in ("left", "centre", "right"):
        png = read_image(tmp_path / name / "frame.png")
        exr = read_exr(tmp_path / name / "frame.exr")
        assert png.shape == (108, 192, 3) and png.max() > 0.1
        assert set(exr) == {"R", "G", "B", "A"} and np.isfinite(exr["R"]).all()
    assert f"under {tmp_path}" in out


def test_render_bad_options_are_one_line_errors(run_cli, tmp_path):
    for args, needle in ((("--bits", "12"), "allowed: 8, 16"), (("--step", "fuzzy"), "allowed: bstep, pstep, gpstep"),
                         (("--viewer", "1,2"), "expected three numbers")):
        code, out, err = run_cli("render", VENUES / "mirror-dome.yaml", "-o", tmp_path / "o", *args)
        assert code == 2, (args, err)
        assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_demo_runs_every_stage_into_one_folder(run_cli, tmp_path, gl_ctx):
    code, out, err = run_cli("demo", "-o", tmp_path, "--scale", "0.125")
    assert code == 0, err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["venue"] == "mirror-dome"
    for sub in ("bake", "maps", "frames", "pictures"):
        assert (tmp_path / sub).is_dir()
    assert (tmp_path / "pictures" / "overview.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "frames" / "proj" / "frame.png").is_file()
    assert s["audience_simulation_vs_direct"]["psnr_db"] > 20
    assert "demo outputs written under" in out and "venue mirror-dome" in out
