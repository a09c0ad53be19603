"""Viewer-dependent perspective map (eq. 34a) and the brightness mask (eq. 32e / 34b). Pure numpy.

These are the float64 references of the GL passes of :class:`toolkit.maps.gl_pass.ViewerMapPass`
(the per-move map-only pass ``shaders/maps/viewer_map_only.*`` and the full map + brightness pass
``shaders/maps/viewer_map.*``); the GLSL twins are in ``shaders/maps/viewer.glsl``. The brightness
does not depend on the eye: the pass computes it once, with :func:`brightness_mask`.

- Perspective map: ``v = normalize(S - O) W'`` for every lit projector pixel (S from the bake's
  world-position pass, O the viewer's eye, W' an optional rotation, world frame by default).
  Masked (0, valid False): unlit pixels, an eye at the surface point (``|S - O| < EYE_EPS_M``) and,
  when normals are given, points whose lit side faces away from the eye (the viewer is behind the
  surface there, e.g. outside the dome).
- Brightness: ``m = q / max(q)`` over the lit pixels with ``q = d^2`` (``inverse_square``; ``d``
  the full projector -> mirror -> surface path), times ``1 / max(cos, min_cos)`` (``incidence``) and
  ``1 / (1 - vignetting rho^2)`` (``vignetting``; ``rho`` the distance from the principal point in
  half-diagonals). The dimmest-lit point gets 1, nearer / head-on points are dimmed to match it.
"""

from __future__ import annotations

import numpy as np

from toolkit.counters import COUNTERS
from toolkit.errors import InputError

EYE_EPS_M = 1e-6
MIN_COS = 0.1


def _eye(eye) -> np.ndarray:
    e = np.asarray(eye, dtype=np.float64).reshape(-1)
    if e.shape != (3,) or not np.isfinite(e).all():
        raise InputError(f"viewer position {eye!r}: expected three finite numbers X,Y,Z (metres)")
    return e


def viewer_dir(points, eye, normals=None):
    """``normalize(S - O)`` and its validity for points S (the numpy twin of ``vstk_viewer_dir``).

    Parameters
    ----------
    points : (..., 3) float64, world metres
    eye : (3,) float64
    normals : (..., 3) float64, optional
        Lit-side normals; a point whose normal faces away from the eye is invalid.

    Returns
    -------
    dirs : (..., 3) float64 (0 where invalid); valid : (...,) bool

    >>> d, ok = viewer_dir(np.array([[0.0, 3.0, 4.0]]), np.zeros(3))
    >>> d.tolist(), ok.tolist()
    ([[0.0, 0.6, 0.8]], [True])
    """
    from toolkit.bake.mirror import row_dot, row_norm  # numpy's sums to the bit, in plane arithmetic

    s = np.asarray(points, dtype=np.float64)
    rel = s - _eye(eye)
    dist = row_norm(rel)
    valid = dist > EYE_EPS_M
    if normals is not None:
        valid &= row_dot(np.asarray(normals, dtype=np.float64), rel) < 0.0
    dirs = np.divide(rel, dist[..., None], out=np.zeros_like(rel), where=valid[..., None])
    return dirs, valid


def viewer_map(world_position, valid, eye, *, normals=None, rotation=None):
    """Perspective map of one projector for a viewer at ``eye`` (eq. 34a).

    Parameters
    ----------
    world_position : (H, W, 3) float64, metres
    valid : (H, W) bool (the bake's hit mask)
    eye : (3,) float64, metres
    normals : (H, W, 3) float64, optional (see :func:`viewer_dir`)
    rotation : (3, 3) float64, optional
        ``W'`` of eq. 34a: the map holds ``dirs @ rotation`` (row vectors times W'), e.g. to express
        the map in the viewer's frame.

    Returns
    -------
    dirs : (H, W, 3) float64 unit (0 where invalid); valid : (H, W) bool
    """
    wp = np.asarray(world_position, dtype=np.float64)
    ok = np.asarray(valid, dtype=bool)
    if wp.shape[:-1] != ok.shape or wp.shape[-1] != 3:
        raise ValueError(f"world_position {wp.shape} and valid {ok.shape} do not match (H, W, 3) / (H, W)")
    dirs, vok = viewer_dir(np.where(ok[..., None], wp, 0.0), eye, normals)
    vok &= ok
    if rotation is not None:
        dirs = dirs @ np.asarray(rotation, dtype=np.float64)
    return np.where(vok[..., None], dirs, 0.0), vok


def vignetting_rho2(size, principal_point=None) -> np.ndarray:
    """``rho^2`` per pixel: squared distance from the principal point in half-diagonals, (H, W)."""
    width, height = (int(x) for x in size)
    cx, cy = (width / 2.0, height / 2.0) if principal_point is None else (float(principal_point[0]),
                                                                           float(principal_point[1]))
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    half_diag2 = (width * width + height * height) / 4.0
    return ((u - cx) ** 2 + (v - cy) ** 2) / half_diag2


def brightness_terms(path_length, cos_incidence=None, rho2=None, *, inverse_square=True, vignetting=0.0,
                     min_cos=MIN_COS):
    """Unnormalized compensation ``q`` (the numpy twin of ``vstk_brightness_q``), any shape."""
    q = np.ones(np.shape(path_length))
    if inverse_square:
        COUNTERS["inverse_square"] += 1
        q = q * np.asarray(path_length, dtype=np.float64) ** 2
    if cos_incidence is not None:
        COUNTERS["incidence"] += 1
        q = q / np.maximum(np.asarray(cos_incidence, dtype=np.float64), min_cos)
    if vignetting > 0.0 and rho2 is not None:
        COUNTERS["vignetting"] += 1
        q = q / np.maximum(1.0 - float(vignetting) * np.asarray(rho2, dtype=np.float64), 1e-3)
    return q


def brightness_mask(path_length, valid, *, cos_incidence=None, inverse_square=True, vignetting=0.0,
                    principal_point=None, min_cos=MIN_COS, q_max=None):
    """Brightness mask of one projector in [0, 1] (eq. 34b with the optional terms).

    Parameters
    ----------
    path_length : (H, W) float64 metres (through the mirror)
    valid : (H, W) bool
    cos_incidence : (H, W) float64, optional -- include the incidence term
    inverse_square : bool -- include ``d^2``
    vignetting : float in [0, 1] -- the projector's relative fall-off at the picture corners
    q_max : float, optional -- the normalizer (default: max over this projector's lit pixels)

    Returns
    -------
    (H, W) float64, 0 outside ``valid``; and the ``q_max`` used.
    """
    ok = np.asarray(valid, dtype=bool)
    rho2 = vignetting_rho2((ok.shape[1], ok.shape[0]), principal_point) if vignetting > 0 else None
    q = brightness_terms(path_length, cos_incidence, rho2, inverse_square=inverse_square,
                         vignetting=vignetting, min_cos=min_cos)
    q = np.where(ok, q, 0.0)
    if q_max is None:
        q_max = float(q.max()) if ok.any() else 1.0
    q_max = q_max if q_max > 0 else 1.0
    return np.clip(q / q_max, 0.0, 1.0), q_max
