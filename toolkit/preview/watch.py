"""``vstk preview --watch``: re-run the preview whenever the venue file changes.

The file is polled (its size and modification time); on a change that has held still for one poll
(a save being written shows a new stamp at every poll, and a truncated-then-written file is never
read between the two) it is reloaded and the preview
rebuilt with the same bake folder, so only the projectors whose cache key changed are re-baked (the
key covers the venue geometry and that projector's own spec: editing one projector's pose re-bakes
it alone; editing the viewer or the content re-bakes nothing). A file that does not load (a save
in progress, a typo) is reported in one line and the last good preview stays.

What an update does not redo: one GL context serves every update (no context or shader set-up per
save); the re-baked projector runs on the GPU where the scene is analytic and its cache files are
written on a thread after the preview has its passes; a pose edit reuses the lens rays (memoized
per lens); the PNG's 3D scene is kept and its arrays updated (Scene3D.update), not rebuilt. Each
update's log line gives the stages' seconds.
"""

from __future__ import annotations

import time
from pathlib import Path

from toolkit.errors import VstkError


def _stamp(path: Path):
    try:
        st = path.stat()
    except OSError:
        return None
    return (st.st_mtime_ns, st.st_size)


class _Settled:
    """Which polled stamps to load: a new one once it has held still for one poll.

    ``ready(stamp)`` is true the first time a stamp (other than the last loaded) is seen at two
    polls in a row; a file being written (a new stamp each poll) or gone (``None``) is not ready.
    """

    def __init__(self):
        self.seen = None    # the stamp at the previous poll
        self.since = None   # perf_counter() at the poll that first saw it (the update's clock starts there)
        self.loaded = None  # the stamp last handed out (loaded, or refused as broken)

    def ready(self, stamp) -> bool:
        still = stamp is not None and stamp == self.seen
        if not still:
            self.seen, self.since = stamp, time.perf_counter()
        if still and stamp != self.loaded:
            self.loaded = stamp
            return True
        return False


def watch_venue(path, *, output, eye=None, content=None, effects=None, scale=0.25, bake_dir=None,
                contrast=None, html=None, png: bool = True, poll_s: float = 0.02, max_updates: int | None = None,
                on_update=None, log=print, **build_kw) -> list[dict]:
    """Watch ``path``; returns the updates made (``max_updates`` of them, or until Ctrl-C).

    Each update is ``{"seconds": from the change seen to the preview written, "rebaked": [...],
    "preview": Preview}``; ``on_update(update)`` is called after each (tests edit the file there).
    """
    from toolkit.gl import gl_context

    with gl_context() as ctx:
        return _watch(path, output, eye, content, effects, scale, bake_dir, contrast, html, png, poll_s, max_updates,
                      on_update, log, ctx, build_kw)


def _watch(path, output, eye, content, effects, scale, bake_dir, contrast, html, png, poll_s, max_updates, on_update,
           log, ctx, build_kw) -> list[dict]:
    from toolkit.bake.cache import wait_for_writes
    from toolkit.preview.run import run_preview
    from toolkit.venue import load_venue

    path = Path(path)
    updates: list[dict] = []
    changes = _Settled()
    keep: dict = {}  # the PNG's 3D scene, updated in place from one save to the next
    log(f"watch: {path} (Ctrl-C to stop)")
    try:
        while max_updates is None or len(updates) < max_updates:
            if changes.ready(_stamp(path)):
                t0 = changes.since  # the wait for the save to hold still counts
                settle = time.perf_counter() - t0
                try:
                    venue = load_venue(path)
                    out = run_preview(venue, output=output, eye=eye, content=content, effects=effects, scale=scale,
                                      bake_dir=bake_dir, contrast=contrast, html=html, log=log, png=png,
                                      ctx=ctx, keep=keep, **build_kw)
                except VstkError as exc:
                    log(f"watch: {exc} (keeping the last preview)")
                    continue
                dt = time.perf_counter() - t0
                stages = {"settle_s": settle, **out["preview"].timings_s}
                stages.update(out.get("timings_s", {}))
                upd = {"seconds": dt, "rebaked": out["preview"].rebaked, "preview": out["preview"], "stages_s": stages}
                updates.append(upd)
                parts = ", ".join(f"{k[:-2]} {v:.2f}" for k, v in stages.items() if k != "total_s")
                log(f"watch: preview updated in {dt:.2f} s; re-baked: {', '.join(upd['rebaked']) or 'nothing (cached)'}"
                    f" ({parts}; cache files written in the background)")
                if on_update is not None:
                    on_update(upd)
                continue
            time.sleep(poll_s)
    except KeyboardInterrupt:
        log("watch: stopped")
    finally:
        wait_for_writes()  # the last bake's cache files land before the watch returns
        sc = keep.get("scene")
        if sc is not None:
            sc.close()
    return updates
