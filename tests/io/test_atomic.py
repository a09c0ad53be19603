import os
import stat

import numpy as np
import pytest

from toolkit.io import atomic_path, atomic_write_text, read_exr, write_exr


def test_atomic_write_gives_ordinary_permissions(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write_text(p, "x")
    old = os.umask(0)
    os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~old


def test_interrupted_write_keeps_the_old_file_and_leaves_no_temp(tmp_path):
    p = tmp_path / "pass.exr"
    write_exr(p, {"R": np.ones((2, 3))})
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(p) as tmp:
            tmp.write_bytes(b"half")
            raise KeyboardInterrupt
    assert read_exr(p)["R"].shape == (2, 3)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["pass.exr"]


def test_exr_refuses_nan_and_round_trips(tmp_path):
    with pytest.raises(ValueError, match="NaN or Inf"):
        write_exr(tmp_path / "bad.exr", {"R": np.array([[np.nan]])})
    assert not (tmp_path / "bad.exr").exists()
    data = np.random.default_rng(1).random((5, 7)).astype(np.float32)
    write_exr(tmp_path / "ok.exr", {"R": data, "A": data * 0})
    back = read_exr(tmp_path / "ok.exr")
    np.testing.assert_array_equal(back["R"], data)
