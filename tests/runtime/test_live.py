"""The live loop: pacing, tracker sample timing, allocation, outputs, stats, and the CLI (Ctrl-C included)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
import tracemalloc
from types import SimpleNamespace

import numpy as np
import pytest

from toolkit.runtime.live import SceneContent, run_live, status_line
from toolkit.runtime.outputs import FramesOutput, NullOutput, VideoOutput, open_output


class StubRenderer:
    """Stands in for VenueRenderer in the loop-logic tests: the same frames every call, ``work_s`` of work."""

    def __init__(self, size=(32, 16), work_s=0.0, during=None, record=True):
        self.signal = np.full((size[1], size[0], 3), 0.5, np.float32)
        self.frames = [SimpleNamespace(name="proj", signal=self.signal)]
        self.eyes = []
        self.work_s = work_s
        self.during = during
        self.record = record

    def render(self, scene, eye, **kw):  # the real signature: download=, only=, frame_index=
        if self.record:
            self.eyes.append(np.array(eye))
        if self.during is not None:
            self.during(len(self.eyes) - 1)
        if self.work_s:
            time.sleep(self.work_s)
        return self.frames, None


def _venue(fps=None, tracking=None):
    live = None if fps is None else SimpleNamespace(target_fps=fps)
    return SimpleNamespace(viewer=SimpleNamespace(position=(0.0, 0.0, 1.2), tracking=tracking), live=live,
                           projectors=[SimpleNamespace(name="proj", resolution=(32, 16))])


def test_paced_at_the_target_rate():
    from toolkit.raster.scene import Scene

    out = NullOutput()
    s = run_live(StubRenderer(), SceneContent(Scene()), out, venue=_venue(fps=50), duration_s=1.0)
    assert s["target_fps"] == 50 and s["end"] == "duration"
    assert 40 <= s["frames"] <= 51, s  # paced (not free-running), and not much slower on a shared machine
    assert out.frames == s["frames"] and s["tracker"] is None


def test_an_overrun_keeps_the_frame_grid_and_a_long_stall_drops_its_slots():
    """Period 20 ms. Every 5th frame overruns by 10 ms and the next, quick, one brings the loop back to
    its slots: ~50 frames in a second, not the ~45 of a loop that shifts every later frame by the
    overrun. A 70 ms stall (3.5 periods) drops the missed slots: no burst of back-to-back frames after it."""
    from toolkit.raster.scene import Scene

    starts = []
    work = lambda k: time.sleep(0.030 if k % 5 == 4 else 0.002)  # noqa: E731
    s = run_live(StubRenderer(during=work), SceneContent(Scene()), NullOutput(), venue=_venue(fps=50),
                 duration_s=1.0, on_frame=lambda t, eye: starts.append(t))
    assert s["frames"] >= 48, s
    assert 8 <= s["late_frames"] <= 14, s

    starts.clear()
    stall = lambda k: time.sleep(0.070 if k == 10 else 0.002)  # noqa: E731
    s = run_live(StubRenderer(during=stall), SceneContent(Scene()), NullOutput(), venue=_venue(fps=50),
                 duration_s=0.6, on_frame=lambda t, eye: starts.append(t))
    gaps = np.diff(starts)  # on_frame gets each frame's start: the gaps between starts
    after = gaps[11:15]  # the frames after the stalled one (frame 10)
    assert np.all(after > 0.012), after  # paced again at once: none back to back
    assert s["late_frames"] <= 3, s


def test_sample_arriving_during_a_frame_is_used_by_the_next():
    from toolkit.raster.scene import Scene
    from toolkit.tracking import Tracker
    from toolkit.venue.schema_live import Tracking

    tr = Tracker(Tracking(port="loop://", smoothing={"enabled": False}), [0.0, 0.0, 1.2])
    tr.push([0.0, 0.0, 1.0], time.monotonic())
    frame_of_push = 5

    def during(k):
        if k == frame_of_push:  # the sample arrives while frame 5 renders
            tr.push([0.0, 0.0, 1.01], time.monotonic())

    rend = StubRenderer(during=during)
    s = run_live(rend, SceneContent(Scene()), NullOutput(), venue=_venue(fps=60), tracker=tr, duration_s=0.25)
    z = [e[2] for e in rend.eyes]
    assert z[frame_of_push] == pytest.approx(1.0, abs=1e-6)          # this frame started before it came
    # the next one uses it, plus the constant-velocity extrapolation by the sample's age (at most
    # 0.1 s at the ~0.12 m/s these two samples imply)
    assert 1.01 - 1e-9 <= z[frame_of_push + 1] <= 1.01 + 0.02
    assert s["latency_samples"] == 2 and s["tracker"]["accepted"] == 2


def test_steady_state_allocates_nothing_per_frame():
    from toolkit.raster.scene import Scene

    rend = StubRenderer(size=(256, 128), record=False)
    frames_seen = [None] * 1000
    n_seen = [0]
    tracemalloc.start()
    try:
        marks = {}

        def on_frame(t, eye):
            n_seen[0] += 1
            if n_seen[0] in (30, 230):
                marks[n_seen[0]] = tracemalloc.get_traced_memory()[0]

        run_live(rend, SceneContent(Scene()), NullOutput(), venue=_venue(fps=1000), duration_s=30,
                 stop=_stop_after(lambda: n_seen[0] >= 231), on_frame=on_frame)
    finally:
        tracemalloc.stop()
    assert marks[230] - marks[30] < 16 * 1024, marks  # no growth over 200 frames


def _stop_after(cond):
    ev = threading.Event()

    def watch():
        while not cond():
            time.sleep(0.002)
        ev.set()

    threading.Thread(target=watch, daemon=True).start()
    return ev


def test_status_line():
    line = status_line({"fps": 59.9, "frame_ms": {"p50": 12.0, "p99": 15.5}, "tracker": {
        "state": "stale", "age_s": 0.61, "port": "reopening", "rejected_total": 3, "diagnosis": None}})
    assert line == "59.9 fps | frame p50 12.0 / p99 15.5 ms | tracker stale, pose 610 ms old [port reopening] | rejected 3"


def test_frames_and_video_outputs(tmp_path):
    import av

    venue = _venue()
    sig = np.linspace(0, 1, 32 * 16 * 3, dtype=np.float32).reshape(16, 32, 3)
    fo = open_output(f"frames:{tmp_path / 'f'}", fps=30, venue=venue)
    assert isinstance(fo, FramesOutput)
    for _ in range(3):
        fo.show([("proj", sig)])
    files = sorted(p.name for p in (tmp_path / "f" / "proj").iterdir())
    assert files == ["frame_000000.png", "frame_000001.png", "frame_000002.png"]  # no temporary left over
    import cv2

    img = cv2.imread(str(tmp_path / "f" / "proj" / "frame_000002.png"))[..., ::-1]
    np.testing.assert_array_equal(img, np.round(sig * 255).astype(np.uint8))
    vo = open_output(f"video:{tmp_path / 'v.mp4'}", fps=30, venue=venue)
    assert isinstance(vo, VideoOutput)
    for _ in range(10):
        assert vo.show([("proj", sig)])
    assert not (tmp_path / "v.mp4").exists()  # written under a temporary name until closed
    vo.close()
    vo.close()
    with av.open(str(tmp_path / "v.mp4")) as c:
        n = sum(1 for _ in c.decode(video=0))
        assert n == 10 and c.streams.video[0].width == 32


@pytest.mark.parametrize("spec,match", [("screen", "allowed: window"), ("frames:", "allowed"),
                                        ("video:x.avi", "must end in .mp4"), ("frames:d:tif", "allowed")])
def test_bad_output_specs(tmp_path, spec, match):
    from toolkit.errors import InputError

    with pytest.raises(InputError, match=match):
        open_output(spec.replace("x.avi", str(tmp_path / "x.avi")), fps=30, venue=_venue())


def _small_venue_file(small_venue):
    _, path = small_venue("mirror-dome", size=(48, 27))
    return path


def test_cli_live_real_renderer_frames_and_stats(small_venue, tmp_path, run_cli):
    path = _small_venue_file(small_venue)
    stats = tmp_path / "stats.json"
    code, out, err = run_cli("live", str(path), "--output", f"frames:{tmp_path / 'out'}", "--duration", "1.5",
                             "--fps", "10", "--stats", str(stats), "--bake", str(tmp_path / "bake"), "--quiet")
    assert code == 0, out + err
    s = json.loads(stats.read_text())
    assert s["frames"] >= 1 and s["output_frames"] == s["frames"] and s["end"] == "duration"
    assert len(list((tmp_path / "out" / "proj").glob("frame_*.png"))) == s["frames"]
    assert "llvmpipe" in s["gl_renderer"] or s["gl_renderer"]
    assert s["cues"]["objects_watched"] >= 1  # the demo scene's animated objects


def test_cli_live_bad_input_is_one_line(small_venue, tmp_path, run_cli):
    path = _small_venue_file(small_venue)
    code, out, err = run_cli("live", str(path), "--output", "screen", "--bake", str(tmp_path / "bake"))
    assert code == 2 and "allowed: window" in err and len(err.strip().splitlines()) == 1, err
    code, out, err = run_cli("live", str(path), "--tracking", "http://x", "--output", "null", "--duration", "1")
    assert code == 2 and "port" in err and len(err.strip().splitlines()) == 1, err


def test_ctrl_c_finalizes_video_and_stats(small_venue, tmp_path):
    """A real SIGINT to a running ``vstk live`` with a UDP tracker: exit 0, a playable video, the stats."""
    import av

    import socket

    path = _small_venue_file(small_venue)
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    free_port_udp = probe.getsockname()[1]
    probe.close()
    video, stats = tmp_path / "show.mp4", tmp_path / "stats.json"
    cmd = [sys.executable, "-m", "toolkit.cli.main", "live", str(path), "--output", f"video:{video}",
           "--stats", str(stats), "--fps", "20", "--bake", str(tmp_path / "bake"),
           "--tracking", f"udp://127.0.0.1:{free_port_udp}", "--protocol", "freed", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    from toolkit.tracking.freed import encode_frame

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    t_end = time.monotonic() + 60
    sent = 0
    try:
        while time.monotonic() < t_end and proc.poll() is None:
            sock.sendto(encode_frame(x_mm=100.0 + sent, y_mm=0.0, z_mm=1500.0), ("127.0.0.1", free_port_udp))
            sent += 1
            time.sleep(0.02)
            if video.with_name(f".{video.stem}.tmp.mp4").exists() and sent > 25:
                break
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    finally:
        sock.close()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    assert "ended: stopped" in out
    s = json.loads(stats.read_text())
    with av.open(str(video)) as c:
        assert sum(1 for _ in c.decode(video=0)) == s["frames"] >= 1
    assert s["tracker"]["accepted"] > 0 and s["tracker"]["port"] in ("open", "closed")
