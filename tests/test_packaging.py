"""An installed (non-editable) vstk carries its shaders as package data and finds them at run time."""

import subprocess
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_wheel_contains_every_shader(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path), str(REPO)],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    (wheel,) = tmp_path.glob("vstk-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    shaders = [p.relative_to(REPO / "shaders").as_posix() for p in (REPO / "shaders").rglob("*")
               if p.suffix in (".glsl", ".comp", ".vert", ".frag")]
    assert len(shaders) > 10
    missing = [s for s in shaders if f"toolkit/shaders/{s}" not in names]
    assert not missing, missing
    assert "toolkit/cli/main.py" in names
    entry = [n for n in names if n.endswith("entry_points.txt")]
    assert entry and "vstk = toolkit.cli.main:main" in zipfile.ZipFile(wheel).read(entry[0]).decode()
