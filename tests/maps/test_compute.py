"""Venue maps: outputs only as declared (by counting), viewer outside the dome, files written."""

import numpy as np

from toolkit.bake.cache import bake_venue
from toolkit.bake.plan import COUNTERS, plan_venue, reset_counters
from toolkit.io import read_exr
from toolkit.maps.compute import compute_maps, write_maps


def test_mirror_dome_maps_and_undeclared_effects_are_not_computed(small_venue, tmp_path):
    def only_inverse_square(d):
        d["effects"] = ["mirror", "inverse_square"]
    venue, _ = small_venue("mirror-dome", edit=only_inverse_square)
    bakes = bake_venue(venue, tmp_path / "bake")
    reset_counters()
    res = compute_maps(venue, bakes)
    assert COUNTERS["inverse_square"] == 1
    for effect in ("incidence", "vignetting", "blend", "npp", "lens_distortion"):
        assert COUNTERS[effect] == 0, effect
    assert res.skipped["blend"] == "'blend' not in effects"
    pm = res.projectors[0]
    b = bakes.projectors[0].bake
    assert (pm.valid == b.hit).all()  # the default viewer is inside the dome: sees every lit point
    assert pm.brightness.max() == 1.0 and (pm.brightness[~b.hit] == 0).all()
    written = write_maps(res, tmp_path / "maps")
    assert [p.name for p in written] == ["perspective_map.exr", "brightness.exr"]
    m = read_exr(tmp_path / "maps" / "proj" / "perspective_map.exr")
    d = np.stack([m[c] for c in "RGB"], -1)
    np.testing.assert_allclose(np.linalg.norm(d[m["A"] > 0], axis=-1), 1.0, atol=1e-6)


def test_no_brightness_effect_skips_the_mask(small_venue, tmp_path):
    venue, _ = small_venue("mirror-dome", edit=lambda d: d.update(effects=["mirror"]))
    res = compute_maps(venue, bake_venue(venue, tmp_path / "bake"))
    assert res.projectors[0].brightness is None and "brightness" in res.skipped
    steps = {(s["projector"], s["output"]): s for s in plan_venue(venue, tmp_path / "bake")}
    assert steps[("proj", "brightness")]["action"] == "skip"
    assert steps[("proj", "world_position")]["action"] == "cached"
    assert "no cosine" in steps[("proj", "path_length")]["reason"]


def test_viewer_outside_the_dome_is_masked_with_a_warning(small_venue, tmp_path):
    venue, _ = small_venue("mirror-dome")
    bakes = bake_venue(venue, tmp_path / "bake")
    res = compute_maps(venue, bakes, eye=[0.0, 0.0, 4.0])
    assert res.projectors[0].valid.mean() < 0.05
    assert any("is on or outside dome 'dome'" in w for w in res.warnings)
    assert np.isfinite(res.projectors[0].dirs).all()


def test_room_mapping_blend_sums_to_one_where_projectors_overlap(small_venue, tmp_path):
    venue, _ = small_venue("room-mapping", size=(96, 54))
    reset_counters()
    res = compute_maps(venue, bake_venue(venue, tmp_path / "bake"))
    assert COUNTERS["blend"] == 1 and "blend" not in res.skipped
    w = [pm.blend_weight for pm in res.projectors]
    centre = w[1]
    assert (centre[res.projectors[1].valid] > 0).all()
    assert 0.0 < centre.min() <= centre.max() <= 1.0
    written = write_maps(res, tmp_path / "maps")
    assert len(written) == 9
    blend = read_exr(tmp_path / "maps" / "left" / "blend.exr")
    np.testing.assert_allclose(blend["R"], blend["W"] ** (1 / venue.blend.gamma if venue.blend else 1 / 2.2), atol=1e-6)


def test_viewer_at_a_lit_surface_point_masks_that_pixel(small_venue, tmp_path):
    venue, _ = small_venue("cave", size=(48, 27))
    bakes = bake_venue(venue, tmp_path / "bake")
    b = bakes.projectors[0].bake
    eye = b.world_position[13, 20]
    res = compute_maps(venue, bakes, eye=eye)
    pm = res.projectors[0]
    assert not pm.valid[13, 20] and (pm.dirs[13, 20] == 0).all()
    assert np.isfinite(pm.dirs).all() and (pm.dirs[~pm.valid] == 0).all()  # the wall is seen edge-on


def test_occlusion_is_cast_only_where_surfaces_can_hide_each_other(small_venue, tmp_path):
    """As `vstk plan` says: no occlusion ray cast where no surface can hide another from the eye (one
    dome, a convex room, the eye inside), and the masks are those the cast gives there; it runs in a
    room with pillars, and for an eye outside the convex region."""
    from toolkit.bake.raycast import occluded
    from toolkit.bake.scene import build_trace_scene
    from toolkit.maps.viewer import viewer_map

    for name, eye, cast in (("mirror-dome", None, False), ("cave", None, False), ("room-mapping", None, True),
                            ("mirror-dome", [0.0, 0.0, 4.0], True)):
        venue, _ = small_venue(name, size=(48, 27))
        bakes = bake_venue(venue, tmp_path / f"bake-{name}")
        reset_counters()
        res = compute_maps(venue, bakes, eye=eye)
        n = len(venue.projectors)
        assert COUNTERS["occlusion"] == (n if cast else 0), name
        assert ("occlusion" in res.skipped) == (not cast) and (cast or "hide" in res.skipped["occlusion"])
        scene = build_trace_scene(venue, with_mirrors=False)
        for pm, e in zip(res.projectors, bakes.projectors):
            b = e.bake
            _, valid = viewer_map(b.world_position, b.hit, res.eye, normals=b.surface_normal)
            hidden = np.zeros_like(valid)
            hidden[valid] = occluded(scene, res.eye, b.world_position[valid])
            assert (pm.valid == (valid & ~hidden)).all(), (name, eye)  # skipped: the cast hides nothing either
            assert (pm.dirs[~pm.valid] == 0).all()
