"""Per-pixel projector rays through the lens (pinhole + distortion, fisheye models, floating NPP).

Frames: rays are produced in the projector frame (OpenCV: +X right, +Y picture-down, +Z along the
optical axis) and moved to the world frame by ``world_from_projector``. Pixel ``(i, j)`` (column,
row) is sampled at its centre.

- Pinhole: continuous pixel coordinates with the picture's top-left *corner* at (0, 0), so the
  centre of pixel ``i`` is ``i + 0.5`` (CONTRACTS.md); ``x_d = (u - cx) / fx`` is the distorted
  normalized coordinate, undistorted by the lens profile (``lens_distortion`` effect), and the ray is
  ``normalize(x, y, 1)``.
- Fisheye by spec string: ``toolkit.projection.parse_model(spec).unproject(st, (W, H))`` with
  ``st = ((i + 0.5) / W, (j + 0.5) / H)``.
- Kannala-Brandt and Mei (``lens.mei``, ``cv2.omnidir``): OpenCV's pixel convention (the centre of
  pixel (0, 0) is (0, 0)).
- Floating no-parallax point (``npp`` effect, FORMULAS.md §5): the ray for incidence angle theta
  starts at ``(0, 0, offset(theta))`` in the projector frame, ``offset`` interpolated linearly in
  the lens' table (clamped at its ends).

Pure numpy; the lens objects come from ``toolkit.venue`` / ``toolkit.projection``.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import NamedTuple

import numpy as np

from toolkit.bake.mirror import normalize
from toolkit.counters import COUNTERS
from toolkit.errors import InputError


class LensRays(NamedTuple):
    """Rays of every pixel in the projector frame.

    origins : (H, W, 3) float64 metres (zero unless the floating NPP is applied)
    dirs : (H, W, 3) float64 unit directions (0 where invalid)
    valid : (H, W) bool (False where the lens has no ray, e.g. outside a fisheye's image circle)
    """

    origins: np.ndarray
    dirs: np.ndarray
    valid: np.ndarray


def pixel_centres(size: tuple[int, int], offset: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre coordinates ``(u, v)``, each ``(H, W)`` float64, ``u = i + offset``.

    >>> u, v = pixel_centres((3, 2))
    >>> u[0].tolist(), v[:, 0].tolist()
    ([0.5, 1.5, 2.5], [0.5, 1.5])
    """
    width, height = _size(size)
    u, v = np.meshgrid(np.arange(width, dtype=np.float64) + offset,
                       np.arange(height, dtype=np.float64) + offset)
    return u, v


def _size(size) -> tuple[int, int]:
    from toolkit.projection.base import check_size

    return check_size(size)


def pinhole_dirs(camera_matrix: np.ndarray, size: tuple[int, int], distortion=None):
    """Pinhole (+ optional distortion) rays of every pixel centre, projector frame.

    Parameters
    ----------
    camera_matrix : (3, 3) float64
        ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in pixels, picture corner at (0, 0).
    size : (width, height)
    distortion : object with ``undistort(xy) -> (xy, valid)``, optional
        ``toolkit.projection.distortion.OpenCVDistortion`` or ``SeedDistortion``.

    Returns
    -------
    dirs : (H, W, 3) float64 unit; valid : (H, W) bool
    """
    k = np.asarray(camera_matrix, dtype=np.float64)
    u, v = pixel_centres(size)
    yd = (v - k[1, 2]) / k[1, 1]
    xd = (u - k[0, 2] - k[0, 1] * yd) / k[0, 0]
    xy = np.stack([xd, yd], axis=-1)
    valid = np.ones(u.shape, dtype=bool)
    if distortion is not None:
        COUNTERS["lens_distortion"] += 1
        xy, valid = distortion.undistort(xy)
        valid = np.asarray(valid, dtype=bool) & np.isfinite(xy).all(axis=-1)
    dirs = normalize(np.concatenate([xy, np.ones(u.shape + (1,))], axis=-1))
    dirs = np.where(valid[..., None], dirs, 0.0)
    return dirs, valid


def model_dirs(model, size: tuple[int, int]):
    """Rays of a perspective model (``unproject(st, size) -> (dirs, valid)``), projector frame."""
    width, height = _size(size)
    u, v = pixel_centres((width, height))
    st = np.stack([u / width, v / height], axis=-1)
    dirs, valid = model.unproject(st, (width, height))
    dirs = np.asarray(dirs, dtype=np.float64)
    valid = np.asarray(valid, dtype=bool) & np.isfinite(dirs).all(axis=-1)
    dirs = np.where(valid[..., None], normalize(np.nan_to_num(dirs)), 0.0)
    return dirs, valid


def kannala_brandt_dirs(kb, size: tuple[int, int]):
    """Rays of a ``KannalaBrandt`` or ``Mei`` lens (cv2 pixel convention: ``unproject(uv)``), projector frame."""
    u, v = pixel_centres(size, offset=0.0)
    dirs, valid = kb.unproject(np.stack([u, v], axis=-1))
    dirs = np.asarray(dirs, dtype=np.float64)
    valid = np.asarray(valid, dtype=bool) & np.isfinite(dirs).all(axis=-1)
    return np.where(valid[..., None], normalize(np.nan_to_num(dirs)), 0.0), valid


def npp_offsets(dirs: np.ndarray, incidence_deg, offset_m) -> np.ndarray:
    """Floating-NPP origin offsets along the optical axis, interpolated per incidence angle.

    Parameters
    ----------
    dirs : (..., 3) float64 unit, projector frame
    incidence_deg, offset_m : (k,) float64
        Increasing incidence angles and the NPP offset (metres, +Z forward) at each.

    Returns
    -------
    (..., 3) float64 origins ``(0, 0, offset(theta))``.

    >>> npp_offsets(np.array([[0.0, 0.0, 1.0]]), [0, 90], [0.0, 0.01]).tolist()
    [[0.0, 0.0, 0.0]]
    """
    COUNTERS["npp"] += 1
    ang = np.asarray(incidence_deg, dtype=np.float64)
    off = np.asarray(offset_m, dtype=np.float64)
    if ang.ndim != 1 or ang.shape != off.shape or ang.size < 1 or np.any(np.diff(ang) <= 0):
        raise InputError("lens.npp: incidence_deg must increase and match offset_m in length")
    d = np.asarray(dirs, dtype=np.float64)
    theta = np.degrees(np.arctan2(np.hypot(d[..., 0], d[..., 1]), d[..., 2]))
    z = np.interp(theta, ang, off)
    out = np.zeros(d.shape)
    out[..., 2] = z
    return out


def lens_rays(lens, size: tuple[int, int], effects=frozenset(("lens_distortion", "npp"))) -> LensRays:
    """Rays of a venue lens (``toolkit.venue`` pinhole or fisheye lens) for every pixel centre.

    ``effects`` gates the optional terms: distortion is applied only with ``lens_distortion``, the
    floating NPP only with ``npp``.
    """
    width, height = _size(size)
    ltype = getattr(lens, "type", "pinhole")
    if ltype == "pinhole":
        dist = lens_distortion(lens) if "lens_distortion" in effects else None
        dirs, valid = pinhole_dirs(lens.camera_matrix((width, height)), (width, height), dist)
    elif ltype == "fisheye":
        kb = getattr(lens, "kannala_brandt", None)
        mei = getattr(lens, "mei", None)
        if mei is not None:
            from toolkit.projection.mei import Mei

            dirs, valid = kannala_brandt_dirs(Mei(mei.fx, mei.fy, mei.cx, mei.cy, mei.xi, k=tuple(mei.k), p=tuple(mei.p)),
                                              (width, height))
        elif kb is not None:
            from toolkit.projection.kannala_brandt import KannalaBrandt

            kbm = KannalaBrandt(kb.fx, kb.fy, kb.cx, kb.cy, k=tuple(kb.k))
            dirs, valid = kannala_brandt_dirs(kbm, (width, height))
        else:
            from toolkit.projection import parse_model

            dirs, valid = model_dirs(parse_model(lens.model), (width, height))
    else:
        raise InputError(f"lens.type {ltype!r}: allowed 'pinhole', 'fisheye'")
    npp = getattr(lens, "npp", None)
    if npp is not None and "npp" in effects:
        origins = np.where(valid[..., None], npp_offsets(dirs, npp.incidence_deg, npp.offset_m), 0.0)
    else:
        origins = np.zeros(dirs.shape)
    return LensRays(origins, dirs, valid)


def lens_distortion(lens):
    """The lens profile's distortion model (``OpenCVDistortion`` / ``SeedDistortion``), or None."""
    spec = getattr(lens, "distortion", None)
    if spec is None:
        return None
    from toolkit.projection.distortion import OpenCVDistortion, SeedDistortion

    model = getattr(spec, "model", "opencv")
    if model == "opencv":
        return OpenCVDistortion(k=tuple(spec.k or ()), p=tuple(spec.p or ()), s=tuple(getattr(spec, "s", None) or ()))
    if model == "seed":
        return SeedDistortion(k=tuple(spec.k or ()), p=tuple(spec.p or ()), q=tuple(getattr(spec, "q", None) or ()))
    raise InputError(f"lens.distortion.model {model!r}: allowed 'opencv', 'seed'")


def rays_to_world(world_from_projector: np.ndarray, rays: LensRays):
    """Move rays to the world frame: ``(origins (n, 3), dirs (n, 3), valid (n,))`` flattened row-major."""
    m = np.asarray(world_from_projector, dtype=np.float64)
    rot, trans = m[:3, :3], m[:3, 3]
    o = _rotate(rays.origins.reshape(-1, 3), rot) + trans
    d = normalize(_rotate(rays.dirs.reshape(-1, 3), rot))
    return o, d, rays.valid.reshape(-1)


def _rotate(v: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """``v @ rot.T`` for (n, 3) rows, as three axpys (numpy's small-matrix matmul is slow here)."""
    return v[:, 0:1] * rot[:, 0] + v[:, 1:2] * rot[:, 1] + v[:, 2:3] * rot[:, 2]


def shader_pinhole(lens, effects) -> bool:
    """True when ``lens``'s rays are an ideal pinhole's under ``effects`` (no distortion or NPP applied),
    so a GPU pass can form them from the camera matrix alone."""
    effects = set(effects)
    if getattr(lens, "type", "pinhole") != "pinhole":
        return False
    if getattr(lens, "distortion", None) is not None and "lens_distortion" in effects:
        return False
    return getattr(lens, "npp", None) is None or "npp" not in effects


_LENS_CACHE: "OrderedDict[str, LensRays]" = OrderedDict()
LENS_CACHE_SIZE = 2  # entries (a 1920x1080 lens holds ~110 MB)


def lens_key(lens, size: tuple[int, int], effects) -> str:
    """What a lens's rays depend on, as a string: the lens spec, the size and the lens effects
    (``lens_distortion``, ``npp``) among ``effects``; not the pose."""
    import json

    dump = lens.model_dump(mode="json") if hasattr(lens, "model_dump") else repr(lens)
    return json.dumps([dump, list(_size(size)), sorted(set(effects) & {"lens_distortion", "npp"})], sort_keys=True,
                      default=repr)


def cached_lens_rays(lens, size: tuple[int, int], effects=frozenset(("lens_distortion", "npp"))) -> LensRays:
    """:func:`lens_rays`, memoized on the lens spec, the size and the lens effects (read-only arrays).

    The rays live in the projector frame, so a pose edit (the alignment loop) reuses them; any edit of
    the lens itself is a new key.
    """
    key = lens_key(lens, size, effects)
    hit = _LENS_CACHE.get(key)
    if hit is not None:
        _LENS_CACHE.move_to_end(key)
        return hit
    rays = lens_rays(lens, size, effects)
    for a in rays:
        a.flags.writeable = False
    _LENS_CACHE[key] = rays
    while len(_LENS_CACHE) > LENS_CACHE_SIZE:
        _LENS_CACHE.popitem(last=False)
    return rays
