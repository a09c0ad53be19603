"""The lit-pixel bilinear sampling of the preview's light (``toolkit.preview.light``) against a
per-point computation written out, and the shared taps against one-off sampling."""

from __future__ import annotations

import numpy as np

from toolkit.preview.light import lit_taps, remap_lit, sample_lit


def _by_hand(img, lit, u, v):
    """Each point on its own: the four pixel centres around it, clamped at the border, weighted
    bilinearly, unlit ones dropped and the rest renormalized; 0 where none is lit."""
    h, w = lit.shape
    out = []
    for uu, vv in zip(u, v):
        x = min(max(uu - 0.5, 0.0), w - 1.0)
        y = min(max(vv - 0.5, 0.0), h - 1.0)
        x0, y0 = min(int(np.floor(x)), w - 2), min(int(np.floor(y)), h - 2)
        fx, fy = x - x0, y - y0
        acc, wsum = 0.0, 0.0
        for yy, xx, wt in ((y0, x0, (1 - fx) * (1 - fy)), (y0, x0 + 1, fx * (1 - fy)),
                           (y0 + 1, x0, (1 - fx) * fy), (y0 + 1, x0 + 1, fx * fy)):
            if lit[yy, xx]:
                acc = acc + wt * img[yy, xx]
                wsum += wt
        out.append(acc / wsum if wsum > 1e-12 else np.zeros_like(img[0, 0]))
    return np.asarray(out)


def test_remap_lit_against_a_per_point_computation():
    rng = np.random.default_rng(3)
    h, w = 9, 13
    lit = rng.random((h, w)) > 0.3
    img2 = rng.random((h, w))
    img3 = rng.random((h, w, 3))
    u = rng.uniform(-1.0, w + 1.0, 400)  # outside the picture too: clamped
    v = rng.uniform(-1.0, h + 1.0, 400)
    np.testing.assert_allclose(remap_lit(img2, lit, u, v), _by_hand(img2, lit, u, v), rtol=0, atol=1e-12)
    np.testing.assert_allclose(remap_lit(img3, lit, u, v), _by_hand(img3, lit, u, v), rtol=0, atol=1e-12)
    # a point whose four neighbours are all unlit samples to 0, not to NaN
    dark = np.zeros((h, w), dtype=bool)
    assert np.array_equal(remap_lit(img3, dark, u[:5], v[:5]), np.zeros((5, 3)))


def test_shared_taps_sample_every_picture_as_one_off_calls():
    rng = np.random.default_rng(4)
    lit = rng.random((20, 30)) > 0.2
    u, v = rng.uniform(0, 30, 1000), rng.uniform(0, 20, 1000)
    taps = lit_taps(lit, u, v)
    for img in (rng.random((20, 30)), rng.random((20, 30, 3))):
        assert np.array_equal(sample_lit(taps, img), remap_lit(img, lit, u, v))


def test_gain_read_at_lit_pixel_centres_is_the_bilinear_gain(small_venue, tmp_path):
    """The quality table's full-white gain reads the passes at the lit pixels' centres (``pixels=``)
    instead of through the bilinear taps: the same lux to the bit, border pixels and every gain term
    (inverse square, incidence, vignetting) included."""
    from toolkit.bake.passes import bake_projector
    from toolkit.preview.light import gain, projector_light

    venue, _ = small_venue("cave", size=(64, 36))
    p = venue.projectors[0]
    b = bake_projector(venue, p)
    active = set(venue.effects) | {"inverse_square", "incidence", "vignetting"}
    lt = projector_light(p, b, active)
    rows, cols = np.nonzero(b.hit)
    assert (cols == 63).any() and (rows == 35).any() and (cols == 0).any()  # border pixels are lit
    want = gain(active, lt, b, cols + 0.5, rows + 0.5)
    got = gain(active, lt, b, cols + 0.5, rows + 0.5, pixels=b.hit)
    assert want.size > 100 and np.array_equal(want, got)
