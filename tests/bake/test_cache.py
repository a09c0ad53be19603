"""Bake cache: viewer/content edits never re-bake, one projector edit re-bakes only it, crash safety."""

import json

import pytest

import toolkit.bake.passes as passes_mod
from toolkit.bake.cache import MANIFEST, bake_venue, trusted
from toolkit.bake.plan import COUNTERS, reset_counters


def _bakes():
    return sorted(k.split(":", 1)[1] for k, v in COUNTERS.items() if k.startswith("bake:") and v)


def test_second_run_is_cached_and_viewer_or_content_edits_do_not_rebake(small_venue, tmp_path):
    venue, _ = small_venue("room-mapping", size=(64, 36))
    out = tmp_path / "bake"
    reset_counters()
    r1 = bake_venue(venue, out)
    assert r1.rebaked == ["left", "centre", "right"] and _bakes() == ["centre", "left", "right"]
    man = json.loads((out / "left" / MANIFEST).read_text())
    assert man["passes"].keys() == {"world_position", "surface_normal", "path_length", "surface_id"}
    assert man["units"] == "metres" and man["tool_version"]

    def edit(d):
        d["viewer"]["position"] = [0.3, 1.0, 1.5]
        d["content"] = {"scene": "builtin:other"}
        d["blend"] = {"gamma": 1.8, "falloff": 0.2}
        d["projectors"][0]["brightness"] = {"lumens": 5000, "gamma": 2.4, "vignetting": 0.3}
    venue2, _ = small_venue("room-mapping", size=(64, 36), edit=edit, file="edited.json")
    reset_counters()
    r2 = bake_venue(venue2, out)
    assert r2.rebaked == [] and _bakes() == []
    assert all(e.cached for e in r2.projectors)
    assert (r2.by_name("left").bake.hit == r1.by_name("left").bake.hit).all()


def test_editing_one_projector_rebakes_only_it(small_venue, tmp_path):
    venue, _ = small_venue("room-mapping", size=(64, 36))
    out = tmp_path / "bake"
    bake_venue(venue, out)

    def nudge(d):
        d["projectors"][1]["pose"]["position"][0] += 0.05
    venue2, _ = small_venue("room-mapping", size=(64, 36), edit=nudge, file="nudged.json")
    reset_counters()
    r = bake_venue(venue2, out)
    assert r.rebaked == ["centre"] and _bakes() == ["centre"]

    def surfaces(d):
        d["effects"] = sorted(set(d.get("effects", [])) - {"incidence"})
    venue3, _ = small_venue("room-mapping", size=(64, 36), edit=lambda d: (nudge(d), surfaces(d)), file="e3.json")
    reset_counters()
    assert bake_venue(venue3, out).rebaked == ["left", "centre", "right"]  # a bake effect changed


def test_interrupted_bake_leaves_nothing_trusted(small_venue, tmp_path, monkeypatch):
    venue, _ = small_venue("cave", size=(48, 27))
    out = tmp_path / "bake"
    r = bake_venue(venue, out)
    key = r.by_name("front").key
    assert trusted(out / "front", key) is not None

    real = passes_mod.write_exr
    calls = {"n": 0}

    def flaky(path, *a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt("simulated Ctrl-C in the middle of a bake")
        return real(path, *a, **k)

    monkeypatch.setattr(passes_mod, "write_exr", flaky)
    with pytest.raises(KeyboardInterrupt):
        bake_venue(venue, out, force=True)
    monkeypatch.setattr(passes_mod, "write_exr", real)
    # two passes of 'front' were rewritten, then the crash: its folder is no longer trusted
    assert not (out / "front" / MANIFEST).exists()
    assert trusted(out / "front", key) is None
    assert not list((out / "front").glob(".*tmp*"))  # no temporary file left behind
    reset_counters()
    r2 = bake_venue(venue, out)
    assert r2.rebaked == ["front"] and _bakes() == ["front"]


def test_a_damaged_pass_file_is_not_trusted(small_venue, tmp_path):
    venue, _ = small_venue("cave", size=(48, 27))
    out = tmp_path / "bake"
    bake_venue(venue, out)
    (out / "left" / "world_position.exr").write_bytes(b"garbage")
    reset_counters()
    assert bake_venue(venue, out).rebaked == ["left"]


def test_a_superseded_background_write_is_cancelled_and_a_wanted_one_waited_for(small_venue, tmp_path,
                                                                                  monkeypatch):
    """--watch: a save that moves the projector again must not wait for the last pose's cache files.
    The new bake cancels a background write of another key between its files (no manifest: nothing
    half-written is trusted, no error reported), but waits for one of its own key (it loads it); the
    writer thread runs at the lowest CPU priority (Linux)."""
    import os
    import sys
    import threading

    import toolkit.bake.cache as cache
    import toolkit.bake.passes as passes

    venue, _ = small_venue("mirror-dome", size=(48, 27))
    p = venue.projectors[0]
    real = passes.write_exr
    files, nice = [], []
    started, gate = threading.Event(), threading.Event()

    def gated(path, chans, **kw):
        nice.append(os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) if hasattr(os, "getpriority") else 19)
        started.set()
        assert gate.wait(30)  # the first file stays in hand until the test has asked for the cancel
        files.append(path.name)
        real(path, chans, **kw)

    monkeypatch.setattr(passes, "write_exr", gated)
    n_err = len(cache.WRITE_ERRORS)
    e = cache.bake_venue(venue, tmp_path, background=True).by_name(p.name)
    assert started.wait(30)
    w = cache._PENDING[cache._folder_key(e.folder)]
    newer = threading.Thread(target=cache._supersede, args=(e.folder, {"another key"}))
    newer.start()
    while not w.cancel.is_set():
        newer.join(0.01)
    gate.set()
    newer.join(30)
    assert not newer.is_alive() and not w.thread.is_alive()
    assert files == [files[0]] and cache.trusted(e.folder, e.key) is None  # stopped after the file in hand
    assert len(cache.WRITE_ERRORS) == n_err and not cache._PENDING
    if sys.platform.startswith("linux"):  # a thread's own nice value
        assert nice[0] == 19

    files.clear()
    res = cache.bake_venue(venue, tmp_path, background=True)  # re-baked (untrusted), written again
    assert res.rebaked == [p.name]
    again = cache.bake_venue(venue, tmp_path, background=True)  # the same key: waits for it, loads it
    assert again.rebaked == [] and len(files) == 5
