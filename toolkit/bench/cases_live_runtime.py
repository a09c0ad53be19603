"""Benchmark section ``live-runtime``: ``vstk live`` end to end on the mirror-dome venue at 1280x720.

Cases (each one run of the real frame loop, paced at the venue's 60 fps target):

* the loop with a stub renderer (tracker, pacing, statistics only): what the runtime itself costs;
* 10k-triangle content (the benchmark scene around the eye), a FreeD tracker at 60 Hz on a real
  pseudo-terminal (a writer process) moving the viewer; the renderer is ``VenueRenderer`` (the GPU
  frame path) through ``toolkit.runtime.live.render_adapter``;
* the same loop and tracker with everything but the raster pass (the frame budget the raster
  backend has): per frame the eye's occlusion update and the compensation of the last raster
  result, the frames to the null output;
* the compensation pass alone at 1280x720: the fragment pass against its compute twin, in one run;
* a 1920x1080 domemaster video at 30 fps (made here with PyAV) through the mirror warp, the loop at
  30 fps (``MediaContent.render_gpu``: YUV planes, GPU directions, GPU compensation): late
  (repeated) frames counted; for a viewer that holds still (no tracker) and for a tracked one (the
  FreeD writer at 60 Hz moving the eye every frame); and the numpy-maps media path (the reference)
  for comparison.

Latency: from the moment the writer process has written the last byte of a tracker frame (its log,
``time.monotonic``, shared by the processes) to the end of the first frame that used it. When a
frame takes seconds (llvmpipe on a loaded machine) the run is stretched to at least
:data:`MIN_FRAMES` frames (180 s at most); warm-up frames are outside the figures.
Targets on llvmpipe (the issue's): >= 30 fps, frame p99 <= 50 ms, latency p99 <= 2 frame periods,
no dropped video frames (none repeated for want of decoding, none skipped).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from toolkit.gl.sync import finish as gl_finish

SCALE = 2.0 / 3.0  # mirror-dome's 1920x1080 projector -> 1280x720
MIN_FRAMES = 8


class _Probe:
    """Wraps a Tracker: remembers the sequence number (FreeD user bytes) each frame's pose used."""

    def __init__(self, tracker):
        self.tr = tracker
        self.seq_used = None

    def pose(self, now=None, out=None):
        self.seq_used = self.tr.last_seq
        return self.tr.pose(now, out)

    def __getattr__(self, name):
        return getattr(self.tr, name)


def _scene(eye, n_tris):
    from toolkit.bench.scenes import bench_scene
    from toolkit.raster.scene import Mesh, Scene

    s = bench_scene(n_tris, eye=eye, distance_m=1.6)
    return Scene(meshes=[Mesh(s.vertices, s.faces, colors=s.colors)])


def _video(path: Path, seconds: float, fps: int = 30, size=(1920, 1080)) -> None:
    import av

    w, h = size
    y, x = np.mgrid[0:h, 0:w]
    with av.open(str(path), "w") as c:
        st = c.add_stream("libx264" if "libx264" in av.codecs_available else "mpeg4", rate=fps)
        st.width, st.height, st.pix_fmt = w, h, "yuv420p"
        st.options = {"preset": "ultrafast"} if st.codec.name == "libx264" else {}
        for i in range(int(seconds * fps)):
            img = np.empty((h, w, 3), np.uint8)
            img[..., 0] = ((x + 8 * i) % 256)
            img[..., 1] = ((y + 4 * i) % 256)
            img[..., 2] = 128
            for p in st.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
                c.mux(p)
        for p in st.encode():
            c.mux(p)


class _NoRaster:
    """A VenueRenderer without its raster pass: the occlusion update for the eye and each projector's
    compensation of the raster result its rasterizer holds (the frame budget left to the raster)."""

    path = "gpu"

    def __init__(self, vr):
        self.vr = vr

    def render(self, scene, eye, **kw):
        from toolkit.maps.viewer import _eye

        e = _eye(eye)
        self.vr._update_occlusion(e)
        frames = [comp.run(self.vr._views[name].rast.out_buf, name) for name, _, comp in self.vr.views()]
        gl_finish(self.vr.ctx)  # the GPU work done within the frame, as VenueRenderer.render's
        return frames, None


def _compare_compensation(ctx, vr, n):
    from toolkit.runtime.gpu_frames import CompensationPass

    name, world, comp = vr.views()[0]
    src = vr._views[name].rast.out_buf
    size = comp.size
    passes = {m: CompensationPass(ctx, size, None, bits=16, method=m) for m in ("fragment", "compute")}
    passes["signal only"] = CompensationPass(ctx, size, None, bits=16, linear=False)
    times = {m: [] for m in passes}
    try:
        for m, p in passes.items():  # warm-up: compile
            p.run(src)
        ctx.finish()
        for _ in range(n):
            for m, p in passes.items():
                t0 = time.perf_counter()
                p.run(src)
                ctx.finish()
                times[m].append(1e3 * (time.perf_counter() - t0))
    finally:
        for p in passes.values():
            p.release()
    return {"n": n, **{m: float(np.median(t)) for m, t in times.items()}}


def _video_row(case, size, s, ms, latency=None) -> dict:
    """A video row: the loop's targets and every video frame shown on time (none repeated for want of
    decoding, none dropped)."""
    r = _row(case, size, s, 30.0, latency)
    r["late"] = f"{s['late_frames']} loop / {ms['late_repeats']} video repeated / {ms['skipped']} video dropped"
    ok = r["targets met"] == "yes" and ms["late_repeats"] == 0 and ms["skipped"] == 0
    r["targets met"] = "yes" if ok else "no"
    return r


def _media_run(ctx, venue, bakes, vid, eye, loop):
    """A fresh MediaContent of ``vid`` warmed up on a VenueRenderer, then ``loop(vr, media)`` (one
    ``run_live``): ``(its result, the media's stats)``."""
    from toolkit.runtime.frames import VenueRenderer
    from toolkit.runtime.media import MediaContent

    media = MediaContent(vid, model="fisheye:fov=180")
    media.start(ctx, venue)
    try:
        with VenueRenderer(ctx, venue, bakes, linear=False) as vr:
            _warm_up(ctx, media, vr, eye)
            out = loop(vr, media)
        return out, media.stats()
    finally:
        media.close()


def _warm_up(ctx, media, vr, eye) -> None:
    """A fresh MediaContent's programs compiled and its first frame shown before the timed run (a new
    instance compiles its own: on llvmpipe that first frame took longer than two frame periods, so the
    loop dropped a slot inside the figures). The run then starts from the video's first frame again,
    which is the one shown."""
    t_end = time.monotonic() + 10
    while media.video is not None and media.video.decoded == 0 and time.monotonic() < t_end:
        time.sleep(0.01)
    for e in (eye, eye + [0.001, 0.0, 0.0], eye):  # the one-pass program, then the still viewer's two
        media.render_gpu(vr, e, 0.0)
    ctx.finish()


def _tracked_run(tmp: Path, eye, run_s: float, loop):
    """``loop(probe, on_frame)`` (one ``run_live``) with a FreeD tracker at 60 Hz on a pseudo-terminal
    (a writer process) moving the viewer: ``(stats, latency {p50, p99} ms, notes)``; latency from the
    writer's last byte of a frame (its log) to the end of the first frame that used it."""
    from toolkit.tracking import Tracker, TrackerReader
    from toolkit.venue.schema_live import Tracking

    run = tempfile.mkdtemp(dir=tmp)  # a pty link, a log and a start flag of this run's own
    link, log, go = str(Path(run) / "ttyTRK"), Path(run) / "writer.jsonl", Path(run) / "go"
    n_frames = int((run_s + 10) * 60)
    writer = subprocess.Popen([sys.executable, "-m", "toolkit.tracking.simulate", "--pty", link, "--protocol",
                               "freed", "--log", str(log), "--script",
                               json.dumps([{"op": "frames", "n": n_frames, "rate_hz": 60}]),
                               "--wait-for", str(go), "--hold", "0.2"])
    try:
        t_end = time.monotonic() + 30
        while not os.path.lexists(link) and time.monotonic() < t_end:
            time.sleep(0.01)
        tcfg = Tracking(port=link, protocol="freed", offset_m=tuple(np.asarray(eye) - [0.0, 0.0, 1.6]))
        tracker = Tracker(tcfg, eye)
        reader = TrackerReader(tcfg, tracker).start()
        while tracker.port_state != "open" and time.monotonic() < t_end:
            time.sleep(0.01)
        go.write_text("go")
        while tracker.accepted < 10 and time.monotonic() < t_end:
            time.sleep(0.01)
        probe = _Probe(tracker)
        ends: list[tuple[float, int | None]] = []
        s = loop(probe, lambda t, e: ends.append((time.monotonic(), probe.seq_used)))
        reader.stop()
    finally:
        writer.kill()
        writer.wait()
    sent = {}
    for line in log.read_text().splitlines():
        e = json.loads(line)
        if e.get("op") == "frame":
            sent[e["seq"] & 0xFFFF] = e["t"]
    lat, seen = [], set()
    for t_end_frame, seq in ends:
        if seq is not None and seq not in seen and seq in sent:
            seen.add(seq)
            lat.append(1e3 * (t_end_frame - sent[seq]))
    latency = {"p50": float(np.percentile(lat, 50)), "p99": float(np.percentile(lat, 99))} if lat else {}
    note = (f"{s['tracker']['accepted']} tracker frames accepted, {s['tracker']['rejected_total']} rejected; "
            f"{len(lat)} distinct samples shown")
    return s, latency, note


def _row(case, size, s, target_fps, latency=None):
    fm = s["frame_ms"]
    period_ms = 1e3 / target_fps
    lat = latency or {}
    ok = (s["fps"] or 0) >= 30 and (fm["p99"] or 1e9) <= 50 and (
        not lat or (lat.get("p99") or 1e9) <= 2 * period_ms)
    return {"case": case, "size": size, "frames": s["frames"], "fps": s["fps"], "frame p50 ms": fm["p50"],
            "frame p99 ms": fm["p99"], "latency p50 ms": lat.get("p50"), "latency p99 ms": lat.get("p99"),
            "late": s["late_frames"], "targets met": "yes" if ok else "no"}


def live_runtime(ctx, cfg) -> list[dict]:
    from toolkit.bake.cache import bake_venue
    from toolkit.raster.scene import Scene
    from toolkit.runtime.frames import VenueRenderer
    from toolkit.runtime.live import SceneContent, run_live
    from toolkit.runtime.media import MediaContent
    from toolkit.runtime.outputs import NullOutput
    from toolkit.venue import default_venue_path, load_venue
    from toolkit.venue.resize import scaled_venue

    seconds = 8.0 if cfg.quick else 20.0
    venue = scaled_venue(load_venue(default_venue_path()), SCALE)
    res = "x".join(str(v) for v in venue.projectors[0].resolution)
    eye = np.asarray(venue.viewer.position, dtype=np.float64)
    rows, notes = [], []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        bakes = bake_venue(venue, tmp / "bake")
        notes.append(f"bake of the 1280x720 venue (once, not in the figures): {time.perf_counter() - t0:.1f} s")

        # 1. the loop itself: a stub renderer returning a kept 1280x720 frame
        sig = np.zeros((venue.projectors[0].resolution[1], venue.projectors[0].resolution[0], 3), np.float32)
        stub = SimpleNamespace(render=lambda scene, e, **kw: ([SimpleNamespace(name="proj", signal=sig)], None))
        s = run_live(stub, SceneContent(Scene()), NullOutput(), venue=venue, duration_s=min(5.0, seconds))
        rows.append(_row("loop only (stub renderer, no tracker): pacing + stats", res, s, 60.0))

        # 2. 10k triangles + a FreeD tracker at 60 Hz on a pty
        scene = _scene(eye, 10_000)
        from toolkit.runtime.live import render_adapter

        with VenueRenderer(ctx, venue, bakes, linear=False) as vr:
            t0 = time.perf_counter()
            render_adapter(vr, scene, eye)  # warm-up: shaders, the rasterizer of the map size
            render_adapter(vr, scene, eye + [0.01, 0.0, 0.0])
            one = time.perf_counter() - t0
            # at least MIN_FRAMES frames even when a frame takes seconds (at most 180 s)
            run_s = min(max(seconds, MIN_FRAMES * one / 2), 180.0)
            s, latency, note = _tracked_run(tmp, eye, run_s, lambda probe, on_frame: run_live(
                vr, SceneContent(scene), NullOutput(), venue=venue, tracker=probe, duration_s=run_s,
                on_frame=on_frame))
        rows.append(_row(f"{scene.triangle_count} triangles, FreeD tracker at 60 Hz (pty), VenueRenderer", res, s,
                         60.0, latency))
        notes.append(f"10k triangles: {note}")

        # 2b. everything but the raster pass: occlusion update + compensation of the kept raster result
        with VenueRenderer(ctx, venue, bakes, linear=False) as vr:
            render_adapter(vr, scene, eye)  # one real raster result in each out_buf
            no_raster = _NoRaster(vr)
            no_raster.render(scene, eye)
            s = run_live(no_raster, SceneContent(scene), NullOutput(), venue=venue, duration_s=min(5.0, seconds))
            rows.append(_row("everything but the raster pass (occlusion update, compensation, null output)", res,
                             s, 60.0))
            comp_ms = _compare_compensation(ctx, vr, 12 if cfg.quick else 30)
        rows.append({"case": "compensation pass alone (out_buf source, every pixel): fragment pass, signal only (live) "
                             "/ with the linear texture / compute twin, median ms", "size": res,
                     "frames": comp_ms["n"], "frame p50 ms": comp_ms["signal only"],
                     "frame p99 ms": None, "fps": None, "latency p50 ms": None, "latency p99 ms": None,
                     "late": f"with linear {comp_ms['fragment']:.1f} / compute {comp_ms['compute']:.1f} ms",
                     "targets met": "-"})
        notes.append(f"compensation at {res}, 16 bits, dithered, all pixels, median of {comp_ms['n']} runs each, "
                     f"interleaved: fragment pass signal only {comp_ms['signal only']:.1f} ms, with the linear texture "
                     f"{comp_ms['fragment']:.1f} ms, compute twin (image stores, the pass before) "
                     f"{comp_ms['compute']:.1f} ms")

        # 3. a 1920x1080 domemaster at 30 fps through the mirror warp
        vid = tmp / "dome.mp4"
        _video(vid, 4.0 if cfg.quick else 8.0)
        media = MediaContent(vid, model="fisheye:fov=180")
        media.start(ctx, venue)
        try:
            with VenueRenderer(ctx, venue, bakes, linear=False) as vr:
                from toolkit.runtime.live import render_adapter

                t0 = time.perf_counter()
                media.render_gpu(vr, eye, 0.0)  # one frame's time (shaders, the world maps' upload)
                ctx.finish()
                one = time.perf_counter() - t0
                sig0, maps0 = render_adapter(vr, Scene(), eye)  # for the reference case below
        finally:
            media.close()
        run_s = min(max(seconds, MIN_FRAMES * one), 180.0)
        s, ms = _media_run(ctx, venue, bakes, vid, eye, lambda vr, media: run_live(
            vr, SceneContent(Scene()), NullOutput(), venue=venue, media=media, fps=30.0, duration_s=run_s))
        rows.append(_video_row(f"1920x1080 domemaster video, 30 fps, through the mirror warp (GPU path, "
                               f"{ms['upload']} upload)", res, s, ms))
        notes.append(f"video through VenueRenderer: {ms['decoded']} frames decoded, {ms['shown']} shown, "
                     f"{ms['late_repeats']} late (due but not decoded: the previous frame was shown again), "
                     f"{ms['skipped']} dropped (decoded, superseded before an output frame showed them)")

        # 3b. the same video for a tracked viewer: the eye moves every frame (the one-pass media path)
        (s, latency, note), ms = _media_run(ctx, venue, bakes, vid, eye, lambda vr, media: _tracked_run(
            tmp, eye, run_s, lambda probe, on_frame: run_live(
                vr, SceneContent(Scene()), NullOutput(), venue=venue, media=media, fps=30.0, tracker=probe,
                duration_s=run_s, on_frame=on_frame)))
        rows.append(_video_row("the same video for a tracked viewer: FreeD at 60 Hz (pty) moving the eye every frame",
                               res, s, ms, latency))
        notes.append(f"tracked video: {ms['decoded']} frames decoded, {ms['shown']} shown, {ms['late_repeats']} late, "
                     f"{ms['skipped']} dropped; {note}")

        # 4. the reference media path: a numpy map (kept) uploaded, the colour read back, numpy compensation
        media = MediaContent(vid, model="fisheye:fov=180")
        media.start(ctx, venue)
        try:
            stub = SimpleNamespace(render=lambda scene, e, **kw: ([], maps0))
            s = run_live(stub, SceneContent(Scene()), NullOutput(), venue=venue, media=media, fps=30.0,
                         duration_s=min(seconds, 6.0))
            ms = media.stats()
        finally:
            media.close()
        rows.append(_video_row("the same video, numpy-maps media path (reference: map kept and uploaded, colour "
                               "read back, numpy compensation)", res, s, ms))
        notes.append(f"numpy-maps media path: {ms['decoded']} frames decoded, {ms['shown']} shown, "
                     f"{ms['late_repeats']} late, {ms['skipped']} dropped")
    return [{
        "id": "live-runtime", "title": "vstk live end to end (mirror-dome venue, 1280x720, null output)",
        "intro": "The real frame loop (toolkit.runtime.live.run_live) paced at 60 fps (30 for the video), the renderer "
                 "VenueRenderer (GPU frame path) through render_adapter; 2D media through MediaContent.render_gpu. "
                 "Latency: last byte of a tracker frame written by the writer "
                 "process -> end of the first frame that used it. Targets (llvmpipe): >= 30 fps, frame p99 <= 50 ms, "
                 "latency p99 <= 2 frame periods, no dropped video frames (none repeated, none skipped).",
        "columns": ["case", "size", "frames", "fps", "frame p50 ms", "frame p99 ms", "latency p50 ms",
                    "latency p99 ms", "late", "targets met"],
        "rows": rows, "notes": notes,
    }]
