"""Float32 EXR passes (perspective maps, world positions, normals, masks).

Channels are named; a pass is a dict ``{name: (height, width) float32}``. The perspective-map
convention is R, G, B = unit direction x, y, z and A = validity.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from toolkit.errors import InputError
from toolkit.io.atomic import atomic_path


def write_exr(path: str | os.PathLike, channels: dict[str, np.ndarray], *, attributes: dict | None = None) -> None:
    """Write float32 channels to ``path`` atomically (ZIP compression, scanline image).

    Parameters
    ----------
    channels : dict of str -> (height, width) array
        Converted to float32. Non-finite values are refused: mask them before writing.
    attributes : dict, optional
        Extra string header attributes (e.g. ``{"vstk.model": "fisheye:fov=180"}``).
    """
    import OpenEXR

    if not channels:
        raise ValueError("write_exr: no channels")
    out = {}
    shape = None
    for name, data in channels.items():
        arr = np.ascontiguousarray(data, dtype=np.float32)
        if arr.ndim != 2:
            raise ValueError(f"write_exr: channel {name!r} has shape {arr.shape}, expected (height, width)")
        if shape is None:
            shape = arr.shape
        elif arr.shape != shape:
            raise ValueError(f"write_exr: channel {name!r} has shape {arr.shape}, others {shape}")
        if not np.isfinite(arr).all():
            raise ValueError(f"write_exr: channel {name!r} holds NaN or Inf; mask invalid pixels first")
        out[name] = arr
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    for key, value in (attributes or {}).items():
        header[key] = str(value)
    with atomic_path(path) as tmp:
        OpenEXR.File(header, out).write(str(tmp))


def read_exr(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read every channel of an EXR file as ``{name: (height, width) float32}``.

    Raises
    ------
    InputError
        If the file is missing or is not a readable EXR image.
    """
    import OpenEXR

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such EXR file")
    try:
        f = OpenEXR.File(str(path), separate_channels=True)
        chans = {name: np.asarray(ch.pixels, dtype=np.float32) for name, ch in f.channels().items()}
    except Exception as exc:
        raise InputError(f"{path}: not a readable EXR file ({exc})") from exc
    return chans
