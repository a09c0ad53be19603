"""The coarse per-tile lists of :mod:`toolkit.raster.binning` (prefiltered, in blocks, threaded) against the
float32 test on every (tile, primitive) pair."""

import numpy as np
import pytest

import toolkit.raster.binning as bn


def _every_pair(cones, cap_axes, bins):
    """The float32 test on the whole (tiles, primitives) matrix, one product: the reference lists."""
    ax = cap_axes.astype(np.float32)
    cb, sb, ab = (bins[:, k].astype(np.float32) for k in range(3))
    g = cones[:, 0, 3].astype(np.float32)[:, None]
    d = cones[:, 0, :3].astype(np.float32) @ ax.T
    d -= cones[:, 1, 0].astype(np.float32)[:, None] * cb
    d += cones[:, 1, 1].astype(np.float32)[:, None] * sb
    ok = (d >= -1e-5) | (g + ab >= np.float32(np.pi))
    ok &= g >= 0
    offsets = np.concatenate([[0], np.cumsum(ok.sum(axis=1))]).astype(np.int32)
    return offsets, np.nonzero(ok)[1].astype(np.int32)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _case(rng, T=70, P=3001, uniform=False):
    """Tiles: cones of 0.05-0.4 rad, a few without valid pixels (-1) and one spread over a hemisphere
    (pi); primitives: small caps, a few large ones (``uniform``: all caps 0.01 rad, so that the
    prefilter's bound is tight), some on the threshold of a tile."""
    cones = np.zeros((T, 2, 4))
    cones[:, 0, :3] = _unit(rng.normal(size=(T, 3)))
    ang = rng.uniform(0.05, 0.4, T)
    if T > 40:
        ang[[3, 17]] = -1.0
        ang[40] = np.pi
    cones[:, 0, 3] = ang
    cones[:, 1, 0] = np.cos(np.clip(ang, 0, np.pi))
    cones[:, 1, 1] = np.sin(np.clip(ang, 0, np.pi))
    axes = _unit(rng.normal(size=(P, 3)))
    b = rng.uniform(0.001, 0.03, P)
    b[:5] = [0.5, 1.0, 2.0, 0.0, 0.2]
    if uniform:
        b[:] = 0.01
    # primitives exactly at the edge of tile 0's cone (angle g + b), where float32 rounding decides
    t0, g0 = cones[0, 0, :3], ang[0]
    perp = _unit(np.cross(t0, rng.normal(size=(50, 3))))
    theta = g0 + b[100:150] + rng.normal(scale=1e-6, size=50)
    axes[100:150] = np.cos(theta)[:, None] * t0 + np.sin(theta)[:, None] * perp
    bins = np.stack([np.cos(b), np.sin(b), b, np.zeros(P)], axis=1)
    return cones, axes, bins


@pytest.mark.parametrize("uniform", [False, True])
@pytest.mark.parametrize("block", [1 << 18, 3 * 64 * 5, 3 * 64 * 2])
def test_coarse_lists_equal_the_test_on_every_pair(rng, monkeypatch, block, uniform):
    """Blocks of 5 and 2 primitives (and the last, single-primitive block merged) give the same lists."""
    monkeypatch.setattr(bn, "BLOCK_MNK", block)
    cones, axes, bins = _case(rng, uniform=uniform)
    want = _every_pair(cones, axes, bins)
    got = bn.coarse_lists(cones, axes, bins)
    assert got[0].dtype == np.int32 and got[1].dtype == np.int32
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    threaded = bn.coarse_lists(cones, axes, bins, threads=2)
    np.testing.assert_array_equal(threaded[0], want[0])
    np.testing.assert_array_equal(threaded[1], want[1])
    counts = np.diff(want[0])
    assert counts[3] == counts[17] == 0 and counts[40] == len(axes)  # no valid pixel / a hemisphere
    assert 0 < counts[0] < len(axes) and want[0][-1] > 2 * len(cones)


def test_coarse_lists_with_a_large_cap_and_a_single_tile(rng):
    cones, axes, bins = _case(rng, T=1, P=400)
    b = bins[:, 2].copy()
    b[7] = 3.1  # g + b >= pi: the full row goes to the test
    bins = np.stack([np.cos(b), np.sin(b), b, np.zeros(len(b))], axis=1)
    for T in (1, 2):
        c = np.repeat(cones, T, axis=0)
        got = bn.coarse_lists(c, axes, bins)
        want = _every_pair(c, axes, bins)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
        assert 7 in got[1]
    assert [len(x) for x in bn.coarse_lists(cones, axes[:0], bins[:0])] == [2, 0]


def test_blocks_never_leave_a_single_row():
    assert bn._blocks(10, 3) == [(0, 3), (3, 6), (6, 10)]
    assert bn._blocks(9, 3) == [(0, 3), (3, 6), (6, 9)]
    assert bn._blocks(1, 3) == [(0, 1)]
    assert bn._blocks(0, 3) == []
