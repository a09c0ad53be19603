"""``toolkit.venue.resize.scaled_venue``: every projector's picture scaled, the geometry unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from toolkit.errors import InputError
from toolkit.venue import DEFAULT_VENUE, load_venue
from toolkit.venue.resize import scaled_venue


def test_scaled_default_venue():
    v = load_venue(DEFAULT_VENUE)
    s = scaled_venue(v, 0.25)
    assert s.projectors[0].resolution == (480, 270)
    np.testing.assert_allclose(s.projectors[0].world_from_projector(), v.projectors[0].world_from_projector())
    k0 = v.projectors[0].lens.camera_matrix(v.projectors[0].resolution)
    k1 = s.projectors[0].lens.camera_matrix(s.projectors[0].resolution)
    np.testing.assert_allclose(k1[:2], k0[:2] * 0.25)  # same rays through the same picture fractions
    assert s.base_dir == v.base_dir and s.surfaces == v.surfaces


def test_kannala_brandt_scaled_about_pixel_centres(write_venue, base_text):
    text = base_text.replace("type: pinhole\n      throw_ratio: 1.8",
                             "type: fisheye\n      kannala_brandt: {fx: 600, fy: 500, cx: 959.5, cy: 539.5}")
    s = scaled_venue(load_venue(write_venue(text)), 0.5)
    kb = s.projectors[0].lens.kannala_brandt
    assert (kb.fx, kb.fy, kb.cx, kb.cy) == (300.0, 250.0, 479.5, 269.5)  # the centre stays the centre


def test_bad_scale():
    with pytest.raises(InputError, match="0 < scale <= 4"):
        scaled_venue(load_venue(DEFAULT_VENUE), 0)
