"""Bake a whole venue with caching: each projector's passes are keyed by what they depend on.

Key of a projector = sha256 over (bake format, tool version, the venue geometry the rays can meet,
this projector's own spec, the effects that change a bake, the bake options). The viewer, the
content, the blend settings and the other projectors are not in it, so editing them never re-bakes;
editing one projector re-bakes only it.

Crash safety: a projector folder is trusted only through its ``manifest.json``, which is written
last (atomically) and records the sha256 of every pass file. A re-bake first removes the old
manifest, so an interrupted bake (Ctrl-C, a crash) leaves a folder that no later run trusts.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

import toolkit
from toolkit.bake.passes import PASS_FILES, ProjectorBake, bake_projector, read_pass_files, write_pass_files
from toolkit.bake.raycast import STATUS_NAMES
from toolkit.io import atomic_write_text

BAKE_FORMAT = "vstk-bake/1"
#: effects whose presence changes what a bake computes
BAKE_EFFECTS = ("mirror", "lens_distortion", "npp", "incidence")
MANIFEST = "manifest.json"


def _sha(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=_json_default).encode()).hexdigest()


def _json_default(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, (set, frozenset)):
        return sorted(x)
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "model_dump"):
        return x.model_dump(mode="json")
    return repr(x)


def _dump(model) -> object:
    if hasattr(model, "model_dump"):
        return model.model_dump(mode="json")
    return model


def file_sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _mesh_files_hash(venue) -> str:
    """Hash of the mesh files the venue refers to (editing a mesh file re-bakes)."""
    h = hashlib.sha256()
    for item in list(venue.surfaces) + list(venue.mirrors):
        f = getattr(item, "file", None)
        if f:
            p = Path(venue.base_dir) / f
            h.update(str(f).encode())
            h.update(file_sha256(p).encode() if p.is_file() else b"missing")
    return h.hexdigest()


def geometry_hash(venue) -> str:
    """Hash of everything a ray can meet: surfaces, mirrors and the mesh files."""
    try:
        from toolkit.venue.hashing import venue_hash_parts

        parts = venue_hash_parts(venue)
        if isinstance(parts, dict) and "surfaces" in parts and "mirrors" in parts:
            return _sha([parts["surfaces"], parts["mirrors"], _mesh_files_hash(venue)])
    except ImportError:
        pass
    return _sha([[_dump(s) for s in venue.surfaces], [_dump(m) for m in venue.mirrors], _mesh_files_hash(venue)])


def projector_hash(venue, projector) -> str:
    try:
        from toolkit.venue.hashing import venue_hash_parts

        parts = venue_hash_parts(venue)
        projs = parts.get("projectors") if isinstance(parts, dict) else None
        if isinstance(projs, dict) and projector.name in projs:
            return str(projs[projector.name])
    except ImportError:
        pass
    return _sha(_dump(projector))


def projector_key(venue, projector, options: dict | None = None) -> str:
    """Cache key of one projector's bake (see the module docstring)."""
    effects = sorted(e for e in venue.effects if e in BAKE_EFFECTS)
    key = {
        "format": BAKE_FORMAT,
        "tool": toolkit.__version__,
        "geometry": geometry_hash(venue),
        "projector": projector_hash(venue, projector),
        "effects": effects,
        "options": options or {},
    }
    if mesh_shapes(venue, (options or {}).get("geometry", "exact")) >= 2:
        # several meshes are cast together in one Embree scene (toolkit.bake.raycast.MeshGroup): a
        # handful of edge pixels differ from the older cast-per-mesh bakes, so those are not trusted
        key["mesh_cast"] = "joint"
    return _sha(key)


def mesh_shapes(venue, geometry: str = "exact") -> int:
    """How many triangle meshes the tracer meets (surfaces, and mirrors with the ``mirror`` effect)."""
    mirrors = list(venue.mirrors) if "mirror" in set(venue.effects) else []
    if geometry == "mesh":
        return len(venue.surfaces) + len(mirrors)
    return sum(s.type == "mesh" for s in venue.surfaces) + sum(m.type != "sphere" for m in mirrors)


@dataclass
class ProjectorEntry:
    name: str
    folder: Path
    key: str
    cached: bool
    bake: ProjectorBake
    warnings: list = field(default_factory=list)


@dataclass
class BakeResult:
    """Result of :func:`bake_venue`: one entry per projector, in venue order."""

    out_dir: Path
    projectors: list
    method: str = "numpy"  # the tracer used for the projectors re-baked by this call

    def by_name(self, name: str) -> ProjectorEntry:
        for e in self.projectors:
            if e.name == name:
                return e
        raise KeyError(name)

    @property
    def rebaked(self) -> list[str]:
        return [e.name for e in self.projectors if not e.cached]


def read_manifest(folder) -> dict | None:
    path = Path(folder) / MANIFEST
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def trusted(folder, key: str) -> dict | None:
    """The manifest of ``folder`` if it matches ``key`` and every pass file is intact, else None."""
    man = read_manifest(folder)
    if not man or man.get("format") != BAKE_FORMAT or man.get("key") != key:
        return None
    for name, info in man.get("passes", {}).items():
        p = Path(folder) / info.get("file", "")
        if not p.is_file() or file_sha256(p) != info.get("sha256"):
            return None
    return man


def load_projector(folder, manifest: dict) -> ProjectorBake:
    bake = read_pass_files(folder, manifest.get("projector"))
    bake.projector_position = np.asarray(manifest.get("projector_position", [0, 0, 0]), dtype=np.float64)
    return bake


def write_projector(bake: ProjectorBake, folder, key: str, venue_hash: str | None = None,
                    options: dict | None = None, cancel: threading.Event | None = None) -> dict:
    """Write a bake's passes, then its manifest (last). ``cancel``: checked before each file; once
    set, :class:`_Cancelled` is raised and no manifest is written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)

    def check(_name=None):
        if cancel is not None and cancel.is_set():
            raise _Cancelled(str(folder))

    paths = write_pass_files(bake, folder, attributes={"vstk.key": key}, before_each=check)
    check()
    passes = {name: {"file": p.name, "sha256": file_sha256(p)} for name, p in paths.items()}
    manifest = {
        "format": BAKE_FORMAT,
        "tool_version": toolkit.__version__,
        "projector": bake.name,
        "key": key,
        "venue_hash": venue_hash,
        "resolution": list(bake.resolution),
        "projector_position": bake.projector_position.tolist(),
        "passes": passes,
        "units": "metres",
        "frame": "world (right-handed, +Z up); arrays (height, width), row 0 = picture top",
        "channels": {
            "world_position": "R,G,B = x,y,z; A = hit",
            "surface_normal": "R,G,B = lit-side normal; A = hit",
            "mirror_normal": "R,G,B = mirror normal; PX,PY,PZ = mirror point; A = usable-cap mask",
            "path_length": "L = path length projector->mirror->surface (m); C = incidence cosine; A = hit",
            "surface_id": "id = venue surface index + 1 (0 = none); status = code",
        },
        "status_codes": {str(k): v for k, v in STATUS_NAMES.items()},
        "options": options or {},
        "stats": bake.stats(),
        "warnings": list(bake.warnings),
        "seconds": bake.seconds,
    }
    atomic_write_text(folder / MANIFEST, json.dumps(manifest, indent=2, sort_keys=True))
    return manifest


def invalidate(folder) -> None:
    """Remove a folder's manifest so that nothing in it is trusted any more."""
    try:
        os.remove(Path(folder) / MANIFEST)
    except FileNotFoundError:
        pass


BAKE_METHODS = ("numpy", "gl", "auto")

# background pass writers by projector folder (see bake_venue(background=True)): folder -> _Write
_PENDING: dict[str, "_Write"] = {}
_PENDING_LOCK = threading.Lock()
WRITE_ERRORS: list[str] = []


class _Cancelled(Exception):
    """A background write given up: a newer bake of its folder has another key (see :func:`_supersede`)."""


@dataclass
class _Write:
    thread: threading.Thread
    key: str
    cancel: threading.Event


def _folder_key(folder) -> str:
    return str(Path(folder).resolve())


def wait_for_writes(folder=None) -> None:
    """Block until the background writes of ``folder`` (default: all folders) are on disk."""
    with _PENDING_LOCK:
        keys = list(_PENDING) if folder is None else [_folder_key(folder)]
        writes = [_PENDING.get(k) for k in keys]
    for w in writes:
        if w is not None:
            w.thread.join()


def _supersede(folder, keys) -> None:
    """Before a bake of ``folder``: wait for its background write if that holds one of ``keys`` (the
    bake may load it), else cancel it (its files are about to be replaced: a --watch save that moves
    the projector again must not wait for the last pose's EXR files) and wait for it to stop."""
    with _PENDING_LOCK:
        w = _PENDING.get(_folder_key(folder))
    if w is None:
        return
    if w.key not in keys:
        w.cancel.set()  # checked between files; the manifest (last) is then never written
    w.thread.join()


def _low_priority() -> None:
    """Run the calling thread at the lowest CPU priority where the OS allows it per thread (Linux:
    a thread is a task with its own nice value), so that a background cache write takes the CPU the
    next update leaves idle instead of half of it (the EXR writer releases the GIL)."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)
    except (AttributeError, OSError):
        pass


def _write_background(bake, folder, key, vh, options) -> None:
    """Write a projector's passes and manifest (last) on a low-priority thread; a failure leaves no
    manifest, so the folder is simply not trusted (and re-baked) later. A cancelled write (a newer
    bake of the folder, :func:`_supersede`) stops between files, leaving no manifest either."""
    fk = _folder_key(folder)
    cancel = threading.Event()

    def work():
        _low_priority()
        try:
            write_projector(bake, folder, key, venue_hash=vh, options=options, cancel=cancel)
        except _Cancelled:
            invalidate(folder)
        except Exception as exc:  # noqa: BLE001 - reported, and the untrusted folder re-bakes
            invalidate(folder)
            WRITE_ERRORS.append(f"bake cache {folder}: {exc}")
        finally:
            with _PENDING_LOCK:
                if _PENDING.get(fk) is not None and _PENDING[fk].thread is threading.current_thread():
                    del _PENDING[fk]

    th = threading.Thread(target=work, name=f"vstk-bake-write:{bake.name}")  # not a daemon: exit waits
    with _PENDING_LOCK:
        _PENDING[fk] = _Write(th, key, cancel)
    th.start()


def bake_method(venue, geometry: str = "exact", method: str = "numpy", ctx=None) -> str:
    """The tracer :func:`bake_venue` uses: ``"numpy"`` (float64, the reference) or ``"gl"`` (float32
    compute pass, analytic scenes). ``"auto"`` is ``"gl"`` where a context is given and the scene allows it."""
    from toolkit.bake.gl_trace import venue_gl_reason

    if method not in BAKE_METHODS:
        from toolkit.errors import InputError

        raise InputError(f"bake method {method!r}: allowed {', '.join(BAKE_METHODS)}")
    if method == "numpy":
        return "numpy"
    why = venue_gl_reason(venue, geometry)
    if method == "gl":
        from toolkit.errors import InputError

        if ctx is None:
            raise InputError("bake method 'gl' needs a GL context")
        if why is not None:
            raise InputError(f"bake method 'gl': {why}; use method 'numpy'")
        return "gl"
    return "gl" if ctx is not None and why is None else "numpy"


def bake_venue(venue, out_dir, *, force: bool = False, geometry: str = "exact", max_bounces: int = 4,
               only: list[str] | None = None,
               progress: Callable[[str, str], None] | None = None, method: str = "numpy", ctx=None,
               background: bool = False) -> BakeResult:
    """Bake every projector of ``venue`` into ``out_dir/<projector>/``, reusing trusted caches.

    Parameters
    ----------
    force : bool
        Re-bake even where the cache is valid.
    only : list of str, optional
        Projector names to bake (others are skipped, not touched).
    progress : callable(name, stage, fraction=None), optional
        Called with stage ``"cached"``, ``"start"``, ``"tracing"`` (with the traced fraction, after
        each chunk of rays) and ``"done"`` for each projector.
    method : "numpy" | "gl" | "auto"
        The tracer (:func:`bake_method`). A GPU bake is float32, not bit-identical to the numpy one:
        its cache key carries ``method: "gl"``, so neither is ever taken for the other.
    ctx : moderngl.Context, optional
        For ``method`` "gl" / "auto".
    background : bool
        Return as soon as the passes are in memory and write the cache files on a thread (the
        manifest last, as always; :func:`wait_for_writes` joins them). A later bake of the same
        folder waits for its pending write first.
    """
    from toolkit.bake.scene import build_trace_scene

    out_dir = Path(out_dir)
    options = {"geometry": geometry, "max_bounces": max_bounces}
    used = bake_method(venue, geometry, method, ctx)
    if used == "gl":
        options["method"] = "gl"  # numpy keys stay as they were: their caches remain trusted
    vh = geometry_hash(venue)
    scene = None
    tracer = None
    entries = []
    try:
        for projector in venue.projectors:
            if only is not None and projector.name not in only:
                continue
            folder = out_dir / projector.name
            key = projector_key(venue, projector, options)
            ref_key = projector_key(venue, projector, {k: x for k, x in options.items() if k != "method"})
            _supersede(folder, {key, ref_key})
            man = None if force else trusted(folder, key)
            if man is None and used == "gl" and not force:
                # a float64 bake (``vstk bake``, a measured calibration bake) serves a GPU request: it is
                # the reference the GPU bake approximates. Never the other way round.
                man = trusted(folder, ref_key)
                key = ref_key if man is not None else key
            if man is not None:
                bake = load_projector(folder, man)
                bake.warnings = list(man.get("warnings", []))
                entries.append(ProjectorEntry(projector.name, folder, key, True, bake, bake.warnings))
                if progress:
                    progress(projector.name, "cached")
                continue
            if progress:
                progress(projector.name, "start")
            invalidate(folder)
            if scene is None:
                scene = build_trace_scene(venue, geometry=geometry)
            if used == "gl" and tracer is None:
                from toolkit.bake.gl_trace import GLTracer

                tracer = GLTracer(ctx, scene)
            step = None
            if progress:
                step = (lambda name: (lambda f: progress(name, "tracing", f)))(projector.name)
            bake = bake_projector(venue, projector, scene=scene, max_bounces=max_bounces, progress=step, tracer=tracer)
            if background:
                _write_background(bake, folder, key, vh, options)
            else:
                write_projector(bake, folder, key, venue_hash=vh, options=options)
            entries.append(ProjectorEntry(projector.name, folder, key, False, bake, list(bake.warnings)))
            if progress:
                progress(projector.name, "done")
    finally:
        if tracer is not None:
            tracer.release()
    return BakeResult(out_dir=out_dir, projectors=entries, method=used)
