"""``--watch``: an edit of one projector's pose re-bakes that projector only, and a broken save keeps
the last preview."""

from __future__ import annotations

import json

import numpy as np
import pytest

from toolkit.bake.plan import COUNTERS, reset_counters


def test_watch_rebakes_only_the_changed_projector(venues, tmp_path):
    from toolkit.preview.watch import watch_venue

    d = venues.repo("room-mapping", size=(48, 27))
    path = venues.write(tmp_path, d)
    edits = iter([
        lambda x: x["projectors"][0]["pose"].update(position=[-2.4, -3.0, 2.4]),  # move 'left'
        lambda x: x["viewer"].update(position=[0.5, -2.0, 1.7]),  # the viewer: no re-bake
    ])
    logs = []

    def edit(update):
        step = next(edits, None)
        if step is None:
            return
        step(d)
        path.write_text(json.dumps(d) + " " * (len(logs) + 1))  # a different size: seen at once

    reset_counters()
    ups = watch_venue(path, output=tmp_path / "p.png", bake_dir=tmp_path / "bake", scale=1.0, png=False,
                      view_size=(48, 48), surface_vertices=1500,
                      max_updates=3, on_update=edit, log=logs.append, poll_s=0.01)
    assert [u["rebaked"] for u in ups] == [["left", "centre", "right"], ["left"], []]
    assert COUNTERS["bake:left"] == 2 and COUNTERS["bake:centre"] == 1 and COUNTERS["bake:right"] == 1
    assert ups[2]["preview"].eye.tolist() == [0.5, -2.0, 1.7]
    assert any("re-baked: left" in m for m in logs)
    # the intent from the eye is rendered again when the eye moves, not when a projector does
    aud = [u["preview"].audience for u in ups]
    if aud[1]["model"] == aud[0]["model"] and np.array_equal(aud[1]["world_from_view"], aud[0]["world_from_view"]):
        assert aud[1]["direct"] is aud[0]["direct"]
    assert aud[2]["direct"] is not aud[1]["direct"]


def test_kept_state_gives_the_figures_of_a_fresh_preview(venues, tmp_path):
    """``build_preview(keep=)`` as --watch calls it: a second preview of the same venue reuses the
    audience view and its intent, and its figures and pictures are those of a preview built afresh."""
    from toolkit.gl import gl_context
    from toolkit.preview.pipeline import build_preview
    from toolkit.venue import load_venue

    venue = load_venue(venues.write(tmp_path, venues.repo("room-mapping", size=(48, 27))))
    kw = dict(scale=1.0, view_size=(48, 48), surface_vertices=1500, bake_dir=tmp_path / "bake")
    keep = {}
    with gl_context() as ctx:
        first = build_preview(venue, ctx=ctx, keep=keep, **kw)
        again = build_preview(venue, ctx=ctx, keep=keep, **kw)
        fresh = build_preview(venue, ctx=ctx, **kw)
        obj = tmp_path / "tri.obj"  # other content, the same view: the intent is rendered again
        obj.write_text("v 0.5 2.0 1.0\nv 1.5 2.0 1.0\nv 1.0 2.0 2.0\nf 1 2 3\n")
        other = build_preview(venue, ctx=ctx, keep=keep, content=str(obj), **kw)
    assert again.audience["direct"] is first.audience["direct"]  # reused, not rendered again
    assert other.audience["model"] == first.audience["model"] and other.audience["direct"] is not first.audience["direct"]
    assert not np.array_equal(other.audience["direct"], first.audience["direct"])
    # the rasterizer's float32 sums are not bit-reproducible from one render to the next: 1e-5
    for key in ("direct", "sim_comp", "sim_raw", "err_comp"):
        assert np.allclose(again.audience[key], fresh.audience[key], rtol=0, atol=1e-5), key
    assert np.mean(again.audience["mask"] != fresh.audience["mask"]) < 0.002
    assert _leaves(again.audience["errors"]) == pytest.approx(_leaves(fresh.audience["errors"]), rel=1e-4, abs=1e-6, nan_ok=True)
    assert _leaves(again.table) == pytest.approx(_leaves(fresh.table), rel=1e-4, abs=1e-6, nan_ok=True)


def _leaves(tree) -> list:
    """The numbers of a nested dict / list, in order (None as nan)."""
    if isinstance(tree, dict):
        return [x for k in sorted(tree) for x in _leaves(tree[k])]
    if isinstance(tree, (list, tuple)):
        return [x for v in tree for x in _leaves(v)]
    if tree is None:
        return [float("nan")]
    return [float(tree)] if isinstance(tree, (int, float)) else []


def test_a_change_is_loaded_once_it_holds_still():
    """A stamp is handed out once it is seen at two polls in a row: a save in progress (a new stamp
    at every poll: truncated, then written) is not read half-way, a vanished file never, and a file
    that has not changed since it was loaded (or refused) is not loaded again."""
    from toolkit.preview.watch import _Settled

    s = _Settled()
    polls = [(1, 10), (1, 10), (1, 10),          # start: loaded at the second poll, once
             (2, 0), (3, 500), (3, 500),         # truncated, then written: only the written one
             None, None, (3, 500), (3, 500),     # renamed away and back unchanged: not again
             (4, 7), (4, 7), (5, 9), (4, 7), (4, 7),  # a passing stamp: nothing new to load
             (5, 9), (5, 9), (4, 7), (4, 7)]  # the old one back after another was loaded: again
    got = [stamp for stamp in polls if s.ready(stamp)]
    assert got == [(1, 10), (3, 500), (4, 7), (5, 9), (4, 7)]


def test_watch_stamp_sees_a_rewrite(tmp_path):
    """The stamp changes when a save changes the file's size or time (what the watch polls)."""
    from toolkit.preview.watch import _stamp

    p = tmp_path / "v.json"
    assert _stamp(p) is None
    p.write_text("{}")
    a = _stamp(p)
    p.write_text("{ }")
    assert _stamp(p) != a and _stamp(p) == _stamp(p)


@pytest.mark.slow
def test_watch_keeps_going_after_a_broken_save(venues, tmp_path):
    from toolkit.preview.watch import watch_venue

    d = venues.repo("room-mapping", size=(48, 27))
    path = venues.write(tmp_path, d)
    logs = []
    state = {"n": 0}

    def edit(update):
        state["n"] += 1
        if state["n"] == 1:
            path.write_text('{"version": 1, "name": ')  # half-written
            # the next poll sees the broken file, logs it, then this good one
            import threading

            threading.Timer(0.3, lambda: path.write_text(json.dumps(d) + "  ")).start()

    ups = watch_venue(path, output=tmp_path / "p.png", bake_dir=tmp_path / "bake", scale=1.0, png=False,
                      view_size=(48, 48), surface_vertices=1500,
                      max_updates=2, on_update=edit, log=logs.append, poll_s=0.05)
    assert len(ups) == 2 and ups[1]["rebaked"] == []
    broken = [m for m in logs if m.startswith("watch: ") and "keeping the last preview" in m]
    assert len(broken) == 1 and "venue.json" in broken[0]


def test_scene3d_update_in_place_equals_a_new_scene(venues, tmp_path):
    """The watch keeps its 3D scene: updated in place to the next preview (a projector moved), its
    renders are those of a scene built for that preview; each view is its own picture."""
    import subprocess
    import sys
    from pathlib import Path

    d = venues.plane(distance=3.0, throw=1.2, size=(64, 36), yaw_deg=25.0, lumens=4000.0, wall_m=(4.0, 2.5))
    path = venues.write(tmp_path / "venue", d)
    script = Path(__file__).resolve().parent / "_scene_update.py"
    run = subprocess.run([sys.executable, str(script), str(path)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    res = json.loads([ln for ln in run.stdout.splitlines() if ln.startswith("RESULT ")][0][len("RESULT "):])
    assert res["updated"] is True
    assert res["updated_vs_fresh"] < 0.5, res     # mean |difference| in 8-bit levels
    assert res["before_vs_fresh"] > 2 * res["updated_vs_fresh"] + 0.5, res  # the move shows
    assert res["between_views"] > 1.0, res       # every shot is drawn for its own camera and layer
