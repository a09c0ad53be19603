"""Perspective maps in chunks on threads: the result does not depend on the chunking or the threads."""

import numpy as np
import pytest

from toolkit.projection import maps, parse_model, perspective_map
from toolkit.projection.base import finite_rows, mask_rows, normalize, pixel_centres
from toolkit.projection.maps import run_chunks, thread_count

SPECS = ["universal:fov=270,k=0.32,l=0.62,s=0.86", "dome:compression=20,tilt=30,offset=0.3", "cubemap",
         "equirect:hfov=200,vfov=100", "vr:fov=100,k1=0.2,k2=0.05,ipd=0.6"]


@pytest.mark.parametrize("spec", SPECS)
def test_map_is_bit_identical_for_any_chunking_and_threads(spec, monkeypatch):
    size = (53, 41)
    whole = parse_model(spec).unproject(pixel_centres(size), size)  # one call, no chunks
    monkeypatch.setattr(maps, "CHUNK_PIXELS", 53 * 3)  # 3 rows per chunk, a partial last chunk
    for threads in (1, 2, 5):
        d, ok = perspective_map(spec, size, threads=threads)
        assert np.array_equal(d, whole[0]) and np.array_equal(ok, whole[1])


def test_run_chunks_covers_every_index_once_and_reraises():
    seen = np.zeros(103, dtype=int)

    def mark(i0, i1):
        seen[i0:i1] += 1

    run_chunks(103, 10, mark, threads=3)
    assert np.all(seen == 1)

    def boom(i0, i1):
        if i0 == 50:
            raise ValueError("chunk 50")

    with pytest.raises(ValueError, match="chunk 50"):
        run_chunks(103, 10, boom, threads=2)
    assert thread_count(4) == 4 and thread_count() >= 1


def test_finite_rows_and_normalize_match_the_reductions():
    rng = np.random.default_rng(5)
    v = rng.normal(size=(500, 3)) * np.exp(rng.uniform(-300, 300, size=(500, 1)))
    v[::7] = 0
    v[::11, 1] = np.nan
    v[::13, 2] = np.inf
    assert np.array_equal(finite_rows(v), np.all(np.isfinite(v), axis=-1))
    with np.errstate(all="ignore"):
        n = np.linalg.norm(v, axis=-1)
        ok = np.isfinite(n) & (n > 0)
        ref = np.where(ok[:, None], v / np.where(ok, n, 1.0)[:, None], 0.0)
        got, gok = normalize(v)
    assert np.array_equal(got, ref) and np.array_equal(gok, ok)
    # a single vector, and float32 stays float32
    d, o = normalize(np.array([3.0, 4.0, 0.0]))
    assert d.tolist() == [0.6, 0.8, 0.0] and bool(o)
    assert normalize(np.ones((2, 3), np.float32))[0].dtype == np.float32


def test_mask_rows_returns_the_input_when_all_valid():
    a = np.arange(6.0).reshape(3, 2)
    assert mask_rows(a, np.ones(3, bool)) is a
    assert mask_rows(a, np.array([True, False, True])).tolist() == [[0, 1], [0, 0], [4, 5]]


def test_small_pages_is_scoped_and_respects_the_users_setting(monkeypatch):
    from toolkit.projection.base import small_pages

    setter = np._core.multiarray._set_madvise_hugepage
    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    before = setter(True)
    try:
        with small_pages():
            with small_pages():
                assert setter(False) is False  # off inside (nested too)
            assert setter(False) is False
        assert setter(True) is True  # back on after the block
        monkeypatch.setenv("NUMPY_MADVISE_HUGEPAGE", "1")
        with small_pages():
            assert setter(True) is True  # the user's explicit choice is left alone
    finally:
        setter(before)
