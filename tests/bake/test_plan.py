"""The pass graph: what runs, what is cached, what is skipped, and why."""

from toolkit.bake.cache import bake_venue
from toolkit.bake.plan import plan_venue


def _steps(venue, bake_dir=None):
    return {(s["projector"], s["output"]): s for s in plan_venue(venue, bake_dir)}


def test_mirror_and_blend_are_skipped_with_reasons(small_venue):
    venue, _ = small_venue("panorama")
    s = _steps(venue)
    assert s[("p1", "mirror_normal")]["action"] == "skip"
    assert s[("p1", "mirror_normal")]["reason"] == "projector has no mirror"
    assert s[("p1", "blend")]["action"] == "run"
    assert s[("p1", "world_position")]["action"] == "run"
    one, _ = small_venue("mirror-dome", edit=lambda d: d.update(effects=["inverse_square"]), file="one.json")
    s1 = _steps(one)
    assert s1[("proj", "mirror_normal")]["action"] == "skip" and "'mirror' not in effects" in s1[("proj", "mirror_normal")]["reason"]
    assert s1[("proj", "blend")]["reason"] == "'blend' not in effects"
    assert "no cosine" in s1[("proj", "path_length")]["reason"]


def test_distortion_ignored_without_the_effect_and_cache_state(small_venue, tmp_path):
    venue, _ = small_venue("room-mapping", size=(32, 18), edit=lambda d: d.update(effects=["blend"]))
    s = _steps(venue)
    assert "distortion ignored: 'lens_distortion' not in effects" in s[("left", "rays")]["reason"]
    assert s[("left", "brightness")]["action"] == "skip"
    bake_venue(venue, tmp_path / "b")
    cached = _steps(venue, tmp_path / "b")
    assert all(cached[(p.name, "world_position")]["action"] == "cached" for p in venue.projectors)
    assert cached[("left", "perspective_map")]["action"] == "run"
