"""The light each projector throws, carried through its baked passes onto surface points.

Model (Lambertian surfaces, mirrors of reflectance 1): a projector of ``lumens`` spreads its flux
evenly over the solid angle ``Omega`` of its picture (luminous intensity ``I = lumens / Omega``,
candela). A surface point S that the projector lights at picture position ``(u, v)`` (found in the
bake by :class:`toolkit.maps.blend.CoverageLocator`: occlusion and the mirror come from the bake,
not from a projected texture) receives, in lux, for a linear pixel value ``c``:

``E = c * I * [1 / d^2] * [cos(incidence)] * [1 - v rho^2] + [black * I / d^2 * cos ...]``

where each bracket is computed only if its effect is active (``inverse_square``: ``d`` the full
path through the mirror, else the projector's median path as a fixed reference distance;
``incidence``; ``vignetting``; ``black_level``: ``c`` becomes ``b + (1 - b) c`` with ``b = 1 / contrast``
(the projector's ``brightness.contrast``), light
wherever the projector lights, content or not). Overlapping projectors add. Every term computed is counted as
``COUNTERS["sim:<effect>"]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toolkit.bake.plan import COUNTERS


@dataclass
class LitTaps:
    """The bilinear taps of continuous pixel coords over the lit pixels of one picture, for sampling
    many pictures at the same points (:func:`sample_lit`): flat pixel indices ``(4, n)``, their
    weights ``(4, n)`` (0 on unlit pixels), and the weights' sum ``(n,)``."""

    shape: tuple
    index: np.ndarray
    weight: np.ndarray
    wsum: np.ndarray


def lit_taps(lit: np.ndarray, u, v) -> LitTaps:
    """:class:`LitTaps` of ``(u, v)`` in a picture whose valid pixels are ``lit (H, W)``."""
    from toolkit.runtime.simulate import bilinear_taps

    lit = np.asarray(lit)
    h, w = lit.shape[:2]
    x0, x1, y0, y1, fx, fy = bilinear_taps((h, w), u, v)
    index = np.stack([y0 * w + x0, y0 * w + x1, y1 * w + x0, y1 * w + x1])
    weight = np.stack([(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy])
    weight = weight * lit.reshape(-1)[index]
    wsum = np.zeros(fx.shape)
    for k in range(4):  # the sum in the order remap_lit always took it
        wsum += weight[k]
    return LitTaps((h, w), index, weight, wsum)


def sample_lit(taps: LitTaps, img: np.ndarray) -> np.ndarray:
    """``img (H, W[, C])`` at the taps' points (weights renormalized over the lit pixels; 0 where a
    point has no lit tap)."""
    img = np.asarray(img, dtype=np.float64)
    flat = img.reshape((taps.shape[0] * taps.shape[1],) + img.shape[2:])
    acc = np.zeros(taps.wsum.shape + img.shape[2:])
    for k in range(4):
        wt = taps.weight[k]
        acc += (wt[:, None] * flat[taps.index[k]]) if img.ndim == 3 else wt * flat[taps.index[k]]
    ok = taps.wsum > 1e-12
    den = np.where(ok, taps.wsum, 1.0)
    return np.where(ok[:, None], acc / den[:, None], 0.0) if img.ndim == 3 else np.where(ok, acc / den, 0.0)


def remap_lit(img: np.ndarray, lit: np.ndarray, u, v) -> np.ndarray:
    """Bilinear samples of ``img (H, W[, C])`` at continuous pixel coords ``(u, v)`` over the ``lit``
    pixels only (weights renormalized; a masked neighbour holds 0 and must not pull the value down)."""
    return sample_lit(lit_taps(lit, u, v), img)


_OMEGA: dict = {}  # solid angles by lens, size and lens effects: a pose edit (--watch) reuses them


def picture_solid_angle(projector, active, size) -> float:
    """Solid angle (sr) of a projector's picture at ``size`` (the sum of its pixels' solid angles).

    It depends on the lens, the size and the lens effects only (not the pose): memoized on them
    (0.6-0.7 s a 1920x1080 projector otherwise, on every --watch save)."""
    from toolkit.bake.rays import lens_key

    lens = projector.lens
    key = lens_key(lens, size, active)
    if key not in _OMEGA:
        if len(_OMEGA) > 64:
            _OMEGA.clear()
        _OMEGA[key] = _picture_solid_angle(lens, size, active)
    return _OMEGA[key]


def _picture_solid_angle(lens, size, active) -> float:
    from toolkit.bake.rays import cached_lens_rays

    rays = cached_lens_rays(lens, tuple(int(x) for x in size), set(active))
    d, ok = rays.dirs, rays.valid
    gu = np.gradient(d, axis=1)
    gv = np.gradient(d, axis=0)
    omega = np.linalg.norm(np.cross(gu, gv), axis=-1)
    # a pixel next to one without a ray (a fisheye's image circle) has a one-sided difference
    # against 0: give it the median of the pixels whose neighbours all have rays
    inner = ok.copy()
    inner[1:, :] &= ok[:-1, :]
    inner[:-1, :] &= ok[1:, :]
    inner[:, 1:] &= ok[:, :-1]
    inner[:, :-1] &= ok[:, 1:]
    bad = ok & ~inner
    if bad.any() and inner.any():
        omega = np.where(bad, np.median(omega[inner]), omega)
    return float(np.sum(np.where(ok, omega, 0.0)))


@dataclass
class ProjectorLight:
    """What :func:`gain` needs of one projector."""

    name: str
    lumens: float
    lumens_given: bool
    intensity_cd: float
    vignetting: float
    principal: tuple
    ref_distance_m: float
    resolution: tuple
    contrast: float = 2000.0  # brightness.contrast: full white / full black (black_level)


def projector_light(projector, bake, active) -> ProjectorLight:
    w, h = bake.resolution
    omega = picture_solid_angle(projector, active, (w, h))
    lumens = float(projector.brightness.lumens)
    cx, cy = w / 2.0, h / 2.0
    if getattr(projector.lens, "type", "") == "pinhole":
        k = projector.lens.camera_matrix((w, h))
        cx, cy = float(k[0, 2]), float(k[1, 2])
    lengths = bake.path_length[bake.hit]
    return ProjectorLight(
        name=projector.name, lumens=lumens, lumens_given="lumens" in projector.brightness.model_fields_set,
        intensity_cd=lumens / omega if omega > 0 else 0.0, vignetting=float(projector.brightness.vignetting),
        contrast=float(getattr(projector.brightness, "contrast", 2000.0)),
        principal=(cx, cy), ref_distance_m=float(np.median(lengths)) if lengths.size else 1.0,
        resolution=(w, h))


def gain(active, light: ProjectorLight, bake, u, v, taps: LitTaps | None = None, *,
         pixels: np.ndarray | None = None) -> np.ndarray:
    """Illuminance (lux) of a full-white pixel at continuous picture coords ``(u, v)`` (n,);
    ``taps``: their :func:`lit_taps` over ``bake.hit``, when the caller has them. ``pixels``: an
    ``(H, W)`` mask of lit pixels whose centres ``(u, v)`` are (in ``np.nonzero`` order): the passes
    are read there directly (what the bilinear taps give at a lit pixel's centre, to the bit)."""
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    if pixels is not None:
        def at(img):
            return np.asarray(img, dtype=np.float64)[pixels]
    else:
        if taps is None and ("inverse_square" in active or "incidence" in active):
            taps = lit_taps(bake.hit, u, v)

        def at(img):
            return sample_lit(taps, img)
    g = np.full(u.shape, light.intensity_cd)
    if "inverse_square" in active:
        COUNTERS["sim:inverse_square"] += 1
        d = at(bake.path_length)
        g = g / np.maximum(d, 1e-6) ** 2
    else:
        g = g / light.ref_distance_m ** 2
    if "incidence" in active:
        COUNTERS["sim:incidence"] += 1
        if bake.cos_incidence is not None:
            cos = at(bake.cos_incidence)
        else:  # a bake without the cosine pass (baked without 'incidence'): from the geometry
            from toolkit.preview.quality import incidence_deg

            cos = at(np.cos(np.radians(incidence_deg(bake))))
        g = g * np.clip(cos, 0.0, 1.0)
    if "vignetting" in active and light.vignetting > 0:
        COUNTERS["sim:vignetting"] += 1
        w, h = light.resolution
        cx, cy = light.principal
        rho2 = ((u - cx) ** 2 + (v - cy) ** 2) / ((w * w + h * h) / 4.0)
        g = g * np.clip(1.0 - light.vignetting * rho2, 0.0, 1.0)
    return g


@dataclass
class Located:
    """Where surface points land in one projector's picture."""

    u: np.ndarray
    v: np.ndarray
    found: np.ndarray


def locate_all(locators, points, surface_id, normals) -> list[Located]:
    """Picture positions of ``points (n, 3)`` in every projector (``locators`` in venue order)."""
    out = []
    for loc in locators:
        u, v, found = loc.locate(points, surface_id, normals=normals)  # found only in lit pixels
        out.append(Located(np.where(found, u, 0.0), np.where(found, v, 0.0), found))
    return out


@dataclass
class LitPoints:
    """What every :func:`light_at` over the same located points shares, per projector: the points
    it finds, their taps over its lit pixels and its full-white gain there (computed once: the
    preview lights the same surface samples with four sets of pictures)."""

    index: list   # per projector: (m,) indices of the found points
    taps: list    # per projector: LitTaps of those points
    gain: list    # per projector: (m,) lux of full white


def lit_points(active, lights, bakes, located) -> LitPoints:
    idx, taps, gains = [], [], []
    for light, bake, loc in zip(lights, bakes, located):
        i = np.flatnonzero(loc.found)
        t = lit_taps(bake.hit, loc.u[i], loc.v[i])
        idx.append(i)
        taps.append(t)
        gains.append(gain(active, light, bake, loc.u[i], loc.v[i], taps=t) if i.size else np.zeros(0))
    return LitPoints(idx, taps, gains)


def light_at(active, lights, bakes, located, pictures, *, contrast: float | None = None,
             points: LitPoints | None = None):
    """Illuminance (lux, RGB) at the located points from every projector's linear ``pictures``.

    Parameters
    ----------
    lights : list of ProjectorLight; bakes : list of ProjectorBake; located : list of Located
    pictures : list of ``(H, W, 3)`` linear frames, or ``None`` entries for full white
    contrast : float, optional -- full-on / full-off ratio for every projector (``black_level`` only;
        default: each projector's ``brightness.contrast``)
    points : :func:`lit_points` of ``located``, to share between calls (made here when None)

    Returns
    -------
    lux : (n, 3) float64; count : (n,) int, how many projectors light each point
    """
    n = located[0].u.shape[0] if located else 0
    lux = np.zeros((n, 3))
    count = np.zeros(n, dtype=np.int64)
    if points is None:
        points = lit_points(active, lights, bakes, located)
    for light, idx, taps, g, pic in zip(lights, points.index, points.taps, points.gain, pictures):
        if idx.size == 0:
            continue
        col = np.ones((idx.size, 3)) if pic is None else sample_lit(taps, pic)
        if "black_level" in active:
            COUNTERS["sim:black_level"] += 1
            black = 1.0 / float(light.contrast if contrast is None else contrast)
            col = black + (1.0 - black) * col
        lux[idx] += col * g[:, None]
        count[idx] += 1
    return lux, count
