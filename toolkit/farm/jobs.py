"""From command-line options to a :class:`SequenceJob`: validate everything, bake once, hash the job.

Every option is checked before any bake or write. The bake is made (or found in its cache) once by
the driver and travels to the workers with the job, so no worker re-bakes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Callable

import numpy as np

from toolkit.errors import InputError
from toolkit.raster.scene import scene_hash  # noqa: F401 (the farm's manifests; re-exported)
from toolkit.raster.steps import DEFAULT_STEP, DEFAULT_TILE
from toolkit.farm.sequence import ViewerPath, check_fps, check_range_in_content, parse_frame_range, read_viewer_path
from toolkit.farm.worker import SequenceJob

FORMATS = {"png": (".png",), "exr": (".exr",), "png+exr": (".png", ".exr")}


def venue_hash(venue) -> str:
    from toolkit.venue.hashing import venue_hash_parts

    parts = venue_hash_parts(venue)
    parts["brightness"] = [p.brightness.model_dump(mode="json") for p in venue.projectors]
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


def _check_sequence_options(frames: str, fps: float, step: str, hsr: str, bits: int, output: str):
    """The options every sequence shares, checked before any work: ``(FrameRange, fps)``."""
    from toolkit.raster.reference import check_options

    rng = parse_frame_range(frames)
    fps = check_fps(fps)
    check_options(step, hsr)
    if bits not in (8, 16):
        raise InputError(f"--bits {bits} (allowed: 8, 16)")
    if output not in FORMATS:
        raise InputError(f"--format {output!r} (allowed: {', '.join(FORMATS)})")
    return rng, fps


@dataclasses.dataclass
class PreparedSequence:
    job: SequenceJob
    frames: list[int]
    projectors: list[str]
    manifest: dict


def prepare_render_sequence(venue_path, out_dir, *, frames: str, fps: float = 30.0, content: str | None = None,
                            viewer=None, viewer_path=None, projectors: list[str] | None = None,
                            step: str = DEFAULT_STEP, hsr: str = "depth", bits: int = 8, scale: float = 1.0,
                            output: str = "png", bake_dir=None,
                            log: Callable[[str], None] = print) -> PreparedSequence:
    """Validate the options, load venue and content, bake (cached), and describe the job."""
    import math

    from toolkit.raster import load_scene
    from toolkit.runtime.session import resolve_scene_spec
    from toolkit.venue import default_venue_path, load_venue
    from toolkit.venue.resize import scaled_venue

    # options first: nothing is read, baked or written before they all hold
    step = DEFAULT_STEP if step is None else step
    rng, fps = _check_sequence_options(frames, fps, step, hsr, bits, output)
    if not (math.isfinite(scale) and 0.01 <= scale <= 4.0):
        raise InputError(f"--scale {scale} (allowed: 0.01 to 4)")
    if viewer is not None and viewer_path is not None:
        raise InputError("--viewer and --viewer-path: give one of them (a fixed eye or a path)")
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: exists and is not a folder (allowed: a new or an existing output folder)")

    v = load_venue(venue_path if venue_path is not None else default_venue_path())
    names = [p.name for p in v.projectors]
    if projectors:
        unknown = [p for p in projectors if p not in names]
        if unknown:
            raise InputError(f"--projector {unknown[0]!r}: not in {v.source_path} (allowed: {', '.join(names)})")
        names = [n for n in names if n in projectors]
    if scale != 1.0:
        v = scaled_venue(v, scale)
    path = read_viewer_path(viewer_path) if viewer_path is not None else ViewerPath.fixed(
        viewer if viewer is not None else v.viewer.position)
    spec = resolve_scene_spec(v, content)
    scene = load_scene(spec)
    check_range_in_content(rng, fps, scene, scene_name=spec)

    from toolkit.bake.cache import bake_venue

    bakes = bake_venue(v, Path(bake_dir) if bake_dir is not None else out_dir / "bake",
                       progress=lambda n, s, *frac: None if frac else log(f"bake {n}: {s}"))
    job = SequenceJob(venue=v, bakes=bakes, scene=scene, viewer=path, fps=fps, step=step, hsr=hsr, bits=bits,
                      formats=FORMATS[output])
    settings = {"fps": fps, "step": step, "hsr": hsr, "bits": bits, "scale": scale, "formats": list(job.formats),
                "viewer_times_s": path.times_s.tolist(), "viewer_positions": path.positions.tolist()}
    man = {"kind": "vstk render sequence", "venue": str(v.source_path), "venue_sha256": venue_hash(v),
           "content": spec, "content_sha256": scene_hash(scene), "settings": settings}
    man["job_key"] = hashlib.sha256(json.dumps(
        {k: man[k] for k in ("venue_sha256", "content_sha256", "settings")}, sort_keys=True).encode()).hexdigest()
    man["frames"] = str(rng)
    man["projectors"] = names
    return PreparedSequence(job, rng.frames, names, man)


def prepare_raster_sequence(map_spec: str, out_dir, *, frames: str, fps: float = 30.0, scene: str = "builtin:demo",
                            eye=(0.0, 0.0, 0.0), viewer_path=None, size=None, step: str = DEFAULT_STEP,
                            hsr: str = "depth", tile: int = DEFAULT_TILE, supersample: int = 1, bits: int = 8,
                            output: str = "png") -> PreparedSequence:
    """``vstk raster --frames``: a domemaster / 360 sequence of ``scene`` in one perspective map."""
    from toolkit.farm.worker import MapSequenceJob
    from toolkit.raster import load_scene
    from toolkit.raster.map_input import load_map, subpixel_map_for

    rng, fps = _check_sequence_options(frames, fps, step, hsr, bits, output)
    if supersample not in (1, 2, 3, 4):
        raise InputError(f"--supersample {supersample}: allowed 1, 2, 3, 4")
    if tile not in (4, 8, 16):
        raise InputError(f"--tile {tile}: allowed 4, 8, 16")
    eye = np.asarray(eye, dtype=np.float64).reshape(3)
    if not np.isfinite(eye).all():
        raise InputError(f"--eye {eye.tolist()}: allowed finite X,Y,Z metres")
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: exists and is not a folder (a sequence writes DIR/frame_NNNNNN.png)")
    path = read_viewer_path(viewer_path) if viewer_path is not None else ViewerPath.fixed(eye)
    dirs, valid = load_map(map_spec, size)
    sub = subpixel_map_for(map_spec, dirs, valid, supersample)
    sc = load_scene(scene)
    check_range_in_content(rng, fps, sc, scene_name=scene)
    job = MapSequenceJob(dirs=dirs, valid=valid, scene=sc, viewer=path, fps=fps, step=step, hsr=hsr, tile=tile,
                         supersample=supersample, subpixel_map=sub, bits=bits, formats=FORMATS[output])
    h = hashlib.sha256()
    for a in (dirs, valid) + (tuple(sub) if sub is not None else ()):
        h.update(np.ascontiguousarray(a).tobytes())
    settings = {"fps": fps, "step": step, "hsr": hsr, "tile": tile, "supersample": supersample, "bits": bits,
                "formats": list(job.formats), "viewer_times_s": path.times_s.tolist(),
                "viewer_positions": path.positions.tolist()}
    man = {"kind": "vstk raster sequence", "map": str(map_spec), "map_sha256": h.hexdigest(), "content": scene,
           "content_sha256": scene_hash(sc), "settings": settings}
    man["job_key"] = hashlib.sha256(json.dumps(
        {k: man[k] for k in ("map_sha256", "content_sha256", "settings")}, sort_keys=True).encode()).hexdigest()
    man["frames"] = str(rng)
    man["projectors"] = [""]
    return PreparedSequence(job, rng.frames, [""], man)


def _video_fingerprint(path: Path) -> str:
    """SHA-256 of the video's size, modification time and its first and last 16 MiB (a show's video can
    be tens of GB: hashing it whole would cost a minute before any frame)."""
    st = path.stat()
    h = hashlib.sha256(f"{st.st_size}:{st.st_mtime_ns}".encode())
    with open(path, "rb") as fh:
        h.update(fh.read(16 << 20))
        if st.st_size > 32 << 20:
            fh.seek(-(16 << 20), 2)
            h.update(fh.read())
    return h.hexdigest()


def prepare_video_convert(source, frames_dir, *, from_spec: str, to_spec: str, size, filter: str) -> PreparedSequence:  # noqa: A002
    """``vstk convert VIDEO --workers N``: every frame of ``source`` reprojected, in chunks, into
    ``frames_dir/frame_NNNNNN.png`` (then assembled into the output video)."""
    import cv2

    from toolkit.farm.worker import VideoConvertJob
    from toolkit.projection import parse_model
    from toolkit.projection.convert import FILTERS

    if filter not in FILTERS:
        raise InputError(f"--filter {filter!r}: unknown (allowed: {', '.join(FILTERS)})")
    src, dst = parse_model(from_spec), parse_model(to_spec)
    source = Path(source).resolve()
    cap = cv2.VideoCapture(str(source))
    if not cap.isOpened():
        raise InputError(f"{source}: not a readable video")
    try:
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 30.0)
    finally:
        cap.release()
    if n <= 0:
        raise InputError(f"{source}: the video has no frames")
    job = VideoConvertJob(str(source), src.spec(), dst.spec(), tuple(size), filter, fps)
    settings = {"from": src.spec(), "to": dst.spec(), "size": list(size), "filter": filter}
    man = {"kind": "vstk convert video", "source": str(source), "source_fingerprint": _video_fingerprint(source),
           "settings": settings}
    man["job_key"] = hashlib.sha256(json.dumps(
        {k: man[k] for k in ("source_fingerprint", "settings")}, sort_keys=True).encode()).hexdigest()
    man["frames"] = f"0:{n}"
    man["projectors"] = [""]
    return PreparedSequence(job, list(range(n)), [""], man)
