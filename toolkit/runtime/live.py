"""The live show loop (``vstk live``): every frame, the tracked eye -> content -> projector frames -> output.

One frame::

    eye   = tracker.pose(t_frame)           (the venue's viewer without a tracker; a sample that
                                             arrived during the previous frame is used now)
    scene = content.scene_at(t)             (keyframe animation; 2D media: an empty scene)
    frames, maps = render_adapter(...)      (the one call into the renderer, VenueRenderer today)
    media.render_gpu(renderer, eye, t)      (fulldome / 360 media instead: sampled through each projector's
                                             world map into its compensation, on the GPU; no raster pass)
    output.show(frames)                     (window, video, numbered pictures, or nothing; the frames
                                             are GPU frames, read back only by an output that needs pixels)

The loop paces itself at the venue's ``live.target_fps`` (default 60) on a fixed grid of frame slots
``t0 + k / fps``: it sleeps until the next slot. A frame that overruns its slot is counted
(``late_frames``) and the next one starts at once, still on the grid: if it is quicker than the period,
the frames after it are back on their slots (a single overrun costs one late frame, not a shift of every
later frame, which would leave the sustained rate under the target although the loop keeps up). A loop
more than one period behind drops the missed slots and takes the grid up from the frame's end (no burst
of frames to catch up). Per-frame statistics go into arrays allocated before the loop, the
eye into one kept array; outputs convert into kept buffers. What is allocated per frame is what
the renderer returns and, for animated content only, the moved objects of ``Scene.at`` (a test
holds the loop's own steady state to no growth).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from typing import Callable

import numpy as np

DEFAULT_FPS = 60.0
#: statistics are kept for at most this many frames (a ring: the newest ones)
STATS_FRAMES = 1 << 16


def render_adapter(renderer, scene, eye) -> tuple[list[tuple[str, object]], object]:
    """THE call into the renderer: ``[(projector name, frame)]`` and the maps.

    ``toolkit.runtime.frames.VenueRenderer.render(scene, eye)``: the GPU frame path (world-position
    rasterizers, GPU compensation). The frames stay on the GPU
    (:class:`toolkit.runtime.gpu_frames.GPUFrame`): nothing is read back here. An output that needs
    pixels takes them with :func:`toolkit.runtime.outputs.signal_of` (the signal texture only, into
    kept buffers); the null output reads nothing. A frame may also be a numpy signal ``(H, W, 3)``
    or anything with a ``signal`` array (stub renderers).
    """
    frames, maps = renderer.render(scene, eye)
    return [(f.name, f) for f in frames], maps


@dataclasses.dataclass
class LiveStats:
    """Per-frame figures in preallocated rings, summarized by :meth:`summary`."""

    capacity: int = STATS_FRAMES

    def __post_init__(self):
        self.frame_ms = np.zeros(self.capacity)
        self.latency_ms = np.zeros(self.capacity)
        self.n = 0
        self.n_latency = 0
        self.late = 0
        self.t_first: float | None = None
        self.t_last: float | None = None

    def add_frame(self, t_start: float, t_end: float) -> None:
        self.frame_ms[self.n % self.capacity] = 1e3 * (t_end - t_start)
        self.n += 1
        if self.t_first is None:
            self.t_first = t_start
        self.t_last = t_end

    def add_latency(self, seconds: float) -> None:
        self.latency_ms[self.n_latency % self.capacity] = 1e3 * seconds
        self.n_latency += 1

    def _pct(self, arr: np.ndarray, n: int) -> dict:
        if n == 0:
            return {"p50": None, "p99": None, "max": None}
        a = arr[:min(n, self.capacity)]
        return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}

    def summary(self) -> dict:
        span = (self.t_last - self.t_first) if self.n > 1 else None
        return {"frames": self.n, "fps": (self.n / span) if span else None, "late_frames": self.late,
                "frame_ms": self._pct(self.frame_ms, self.n),
                "tracker_latency_ms": self._pct(self.latency_ms, self.n_latency),
                "latency_samples": self.n_latency}


class SceneContent:
    """A 3D scene; animated when it has keyframes or velocities (looped over ``duration_s`` if set)."""

    kind = "scene"

    def __init__(self, scene, duration_s: float | None = None):
        self.scene = scene
        self.duration_s = duration_s
        self.animated = _is_animated(scene)

    def scene_at(self, t_s: float):
        if not self.animated:
            return self.scene
        if self.duration_s:
            t_s = t_s % self.duration_s
        return self.scene.at(t_s)


def _is_animated(scene) -> bool:
    for group in (scene.meshes, scene.lines, scene.particles):
        for obj in group:
            if getattr(obj, "keyframes", None) or np.any(np.asarray(getattr(obj, "velocity", (0, 0, 0)))):
                return True
    return False


def status_line(s: dict) -> str:
    """``60.0 fps | frame p50 12.1 / p99 15.0 ms | tracker tracking, pose 8 ms old | rejected 0``."""
    fps = f"{s['fps']:.1f}" if s.get("fps") else "-"
    fm = s.get("frame_ms", {})
    p50 = f"{fm['p50']:.1f}" if fm.get("p50") is not None else "-"
    p99 = f"{fm['p99']:.1f}" if fm.get("p99") is not None else "-"
    tr = s.get("tracker")
    if tr is None:
        t = "no tracker (venue viewer)"
    else:
        age = f", pose {1e3 * tr['age_s']:.0f} ms old" if tr.get("age_s") is not None else ""
        port = "" if tr["port"] == "open" else f" [port {tr['port']}]"
        t = f"tracker {tr['state']}{age}{port} | rejected {tr['rejected_total']}"
        if tr.get("diagnosis"):
            t += f" | {tr['diagnosis']}"
    return f"{fps} fps | frame p50 {p50} / p99 {p99} ms | {t}"


def run_live(renderer, content, output, *, venue, tracker=None, media=None, fps: float | None = None,
             duration_s: float | None = None, stop: threading.Event | None = None,
             on_status: Callable[[dict], None] | None = None, status_every_s: float = 0.5,
             on_frame: Callable[[float, np.ndarray], None] | None = None, clock=time.monotonic) -> dict:
    """Run the frame loop until ``duration_s``, ``stop`` is set, the output ends it, or Ctrl-C.

    Parameters
    ----------
    renderer : VenueRenderer (through :func:`render_adapter`)
    content : SceneContent or media content (``scene_at(t)``; media also ``render(maps, signals)``)
    output : an output of :mod:`toolkit.runtime.outputs`
    venue : the Venue (target rate, default viewer)
    tracker : toolkit.tracking.Tracker or None (the venue's viewer position)
    on_frame : called after each frame with ``(t_since_start_s, eye (3,))`` (cues, tests)

    Returns
    -------
    dict: the stats (``frames``, ``fps``, ``frame_ms`` p50/p99/max, ``tracker_latency_ms``, ...).
    """
    live_cfg = getattr(venue, "live", None)
    fps = float(fps or (live_cfg.target_fps if live_cfg is not None else DEFAULT_FPS))
    period = 1.0 / fps
    stop = stop or threading.Event()
    stats = LiveStats()
    eye = np.asarray(venue.viewer.position, dtype=np.float64).copy()
    last_sample = None
    gpu_media = media is not None and hasattr(media, "render_gpu") and getattr(renderer, "path", None) == "gpu"
    reason = "duration"
    t0 = clock()
    next_t = t0
    next_status = t0 + status_every_s
    try:
        while True:
            t_frame = clock()
            if stop.is_set():
                reason = "stopped"
                break
            if duration_s is not None and t_frame - t0 >= duration_s:
                break
            if tracker is not None:
                sample_t = tracker.last_sample_time()
                tracker.pose(t_frame, out=eye)
            else:
                sample_t = None
            if gpu_media:  # 2D media on the GPU path: sampled into each projector's compensation, no raster
                signals = media.render_gpu(renderer, eye, t_frame - t0)
            else:
                scene = content.scene_at(t_frame - t0)
                signals, maps = render_adapter(renderer, scene, eye)
                if media is not None:
                    signals = media.render(maps, signals, t_frame - t0)
            keep = output.show(signals)
            t_end = clock()
            stats.add_frame(t_frame, t_end)
            if sample_t is not None and sample_t != last_sample:
                stats.add_latency(t_end - sample_t)  # the first frame that shows this sample
                last_sample = sample_t
            if on_frame is not None:
                on_frame(t_frame - t0, eye)
            if not keep:
                reason = "output closed"
                break
            if on_status is not None and t_end >= next_status:
                next_status = t_end + status_every_s
                on_status(_snapshot(stats, tracker, t_end))
            next_t += period
            if next_t < t_end:
                stats.late += 1
                if t_end - next_t > period:  # a period behind: the missed slots are dropped
                    next_t = t_end
            wait = next_t - clock()
            if wait > 0:
                stop.wait(wait)
    except KeyboardInterrupt:
        reason = "interrupted"
    out = _snapshot(stats, tracker, clock())
    out.update({"target_fps": fps, "end": reason, "output": getattr(output, "name", "?"),
                "output_frames": getattr(output, "frames", None)})
    if media is not None and hasattr(media, "stats"):
        out["media"] = media.stats()
    return out


def _snapshot(stats: LiveStats, tracker, now: float) -> dict:
    s = stats.summary()
    s["tracker"] = tracker.status(now) if tracker is not None else None
    return s
