"""The perspective-model family: one vocabulary (``unproject`` / ``project``) and the AOV types.

Picture coordinates ``st`` are in ``[0, 1]^2`` (``s`` along the width, ``t`` down the height, pixel
centres at ``(i + 0.5) / W``). Most models work in *view coordinates* ``f = (2 st - 1) * scale`` where
``scale`` depends on the angle-of-view type and the aspect ``a = W / H`` ([F] §2):

=================  ============================
``horizontal``     ``(1, 1/a)``
``vertical``       ``(a, 1)``
``diagonal``       ``(a, 1) / sqrt(1 + a^2)``
``horizontal4x3``  ``(0.75 a, 0.75)``
=================  ============================

Directions are unit vectors in the OpenCV camera frame (+X right, +Y down, +Z forward).
Invalid entries are 0 and flagged ``valid=False``; nothing returns NaN or Inf.
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError

__all__ = ["AOV_TYPES", "PerspectiveModel", "ViewModel", "aov_scale", "finite_rows", "mask_rows", "normalize",
           "pixel_centres", "small_pages"]

AOV_TYPES = ("horizontal", "vertical", "diagonal", "horizontal4x3")


def aov_scale(fov_type: str, size) -> np.ndarray:
    """``(2,)`` float64 scale from ``2 st - 1`` to view coordinates for an AOV type and ``size=(W, H)``.

    >>> aov_scale("vertical", (200, 100)).tolist()
    [2.0, 1.0]
    """
    w, h = _size(size)
    a = w / h
    if fov_type == "horizontal":
        return np.array([1.0, 1.0 / a])
    if fov_type == "vertical":
        return np.array([a, 1.0])
    if fov_type == "diagonal":
        return np.array([a, 1.0]) / np.sqrt(1.0 + a * a)
    if fov_type == "horizontal4x3":
        return np.array([0.75 * a, 0.75])
    raise InputError(f"fov_type={fov_type!r}: unknown AOV type (allowed: {', '.join(AOV_TYPES)})")


def check_size(size) -> tuple[int, int]:
    """``(width, height)`` as two ints >= 1, or an InputError naming the bad value."""
    try:
        w, h = (int(v) for v in size)
    except Exception as exc:
        raise InputError(f"size={size!r}: expected (width, height)") from exc
    if w < 1 or h < 1:
        raise InputError(f"size={size!r}: width and height must be >= 1")
    return w, h


_size = check_size


def pixel_centres(size, rows=None) -> np.ndarray:
    """``(H, W, 2)`` float64 picture coordinates of the pixel centres (optionally rows ``r0:r1``)."""
    w, h = _size(size)
    r0, r1 = (0, h) if rows is None else rows
    s = (np.arange(w) + 0.5) / w
    t = (np.arange(r0, r1) + 0.5) / h
    return np.stack(np.meshgrid(s, t), axis=-1)


class small_pages:  # noqa: N801  (used like a function: ``with small_pages(): ...``)
    """Context: numpy does not ask for transparent huge pages for the arrays allocated inside.

    numpy madvises every array of 4 MB or more for 2 MB pages. Big maps and resampling plans allocate
    hundreds of MB of fresh arrays per call; on the 2-core VM of the benchmark a huge-page fault is
    slow and serializes the worker threads (seconds of system time per 4096x4096 map, against 0.3 s
    with 4 KB pages). Scoped: the previous setting comes back on exit. A user's explicit
    ``NUMPY_MADVISE_HUGEPAGE`` environment variable wins (then nothing is changed).
    """

    def __enter__(self):
        import os

        self._prev = None
        setter = getattr(getattr(np, "_core", None), "multiarray", None)
        setter = getattr(setter, "_set_madvise_hugepage", None)
        if setter is not None and "NUMPY_MADVISE_HUGEPAGE" not in os.environ:
            self._setter = setter
            self._prev = setter(False)
        return self

    def __exit__(self, *exc):
        if self._prev is not None:
            self._setter(self._prev)
        return False


def finite_rows(a: np.ndarray) -> np.ndarray:
    """``(...)`` bool: every entry along the last axis is finite (``np.all(np.isfinite(a), axis=-1)``).

    Component by component: numpy's reduction over a short last axis is several times slower than
    a few element-wise passes, and perspective maps call this on every pixel.
    """
    a = np.asarray(a)
    ok = np.asarray(np.isfinite(a[..., 0]))
    for i in range(1, a.shape[-1]):
        ok &= np.isfinite(a[..., i])
    return ok


def _norm(v: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(v, axis=-1)`` for real ``v``, the same sum order (((x^2 + y^2) + z^2) ...) but
    element-wise (the reduction over a short last axis is slow)."""
    s = np.asarray(v[..., 0] * v[..., 0])
    for i in range(1, v.shape[-1]):
        s += v[..., i] * v[..., i]
    return np.sqrt(s, out=s)


def normalize(v: np.ndarray, valid: np.ndarray | None = None):
    """Unit vectors along the last axis; zero vectors (and ``~valid``) become 0 with ``valid=False``."""
    v = np.asarray(v)
    if not np.issubdtype(v.dtype, np.floating):
        v = v.astype(np.float64)
    n = _norm(v)
    ok = np.isfinite(n) & (n > 0)
    if valid is not None:
        ok &= valid
    if ok.all():  # the usual case of a map: skip the masking passes
        return v / n[..., None], ok
    return np.where(ok[..., None], v / np.where(ok, n, 1.0)[..., None], 0.0), ok


def mask_rows(a: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """``np.where(ok[..., None], a, 0)``, or ``a`` itself when every row is valid (saves a pass)."""
    if ok.all():
        return a
    return np.where(ok[..., None], a, 0.0)


def as_points(x, n: int, name: str) -> np.ndarray:
    x = np.asanyarray(x, dtype=np.float64)
    if x.shape[-1:] != (n,):
        raise ValueError(f"{name} must have shape (..., {n}), got {x.shape}")
    return x


#: slack of the ``[0, 1]^2`` test in :meth:`PerspectiveModel.project` (rounding at the picture edge)
EDGE_SLACK = 1e-12


def _inside(st, ok):
    """Mask ``st`` to ``[0, 1]^2`` (with :data:`EDGE_SLACK`, clipped); invalid entries become 0."""
    ok = ok & finite_rows(st)
    st = mask_rows(st, ok)
    for i in range(st.shape[-1]):
        ok &= (st[..., i] >= -EDGE_SLACK) & (st[..., i] <= 1.0 + EDGE_SLACK)
    return mask_rows(np.clip(st, 0.0, 1.0), ok), ok


def _guarded(fn):
    """Run ``fn`` with floating-point warnings off and re-mask anything non-finite it returns.

    Every model masks its own invalid inputs; this is the last line of the "no NaN/Inf ever leaves a
    function" rule, for overflow on absurd inputs (1e300) and the like.
    """
    import functools

    @functools.wraps(fn)
    def wrapper(self, x, size):
        with np.errstate(all="ignore"):
            out, ok = fn(self, x, size)
            out = np.asarray(out)
            ok = np.asarray(ok, dtype=bool) & finite_rows(out)
            out = mask_rows(out, ok)
        return out, ok

    wrapper._guarded = True
    return wrapper


class PerspectiveModel:
    """A perspective model: picture coordinates <-> unit view directions.

    Subclasses set :attr:`name` and implement :meth:`unproject` and :meth:`project`; ``spec()`` gives
    the spec string that :func:`toolkit.projection.parse_model` turns back into an equal model.
    """

    name = "model"
    #: whether :meth:`project` exists (every model in this package has one)
    has_inverse = True

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        for meth in ("unproject", "project"):
            if meth in cls.__dict__ and not getattr(cls.__dict__[meth], "_guarded", False):
                setattr(cls, meth, _guarded(cls.__dict__[meth]))

    def __init__(self, **params):
        self.params = dict(params)

    def spec(self) -> str:
        """The spec string ``NAME:key=value,...`` of this model."""
        from toolkit.projection.spec import format_spec

        return format_spec(self.name, self.params)

    def __repr__(self):
        return f"<{type(self).__name__} {self.spec()}>"

    def __eq__(self, other):
        return type(self) is type(other) and self.params == other.params

    def __hash__(self):
        return hash((type(self).__name__, self.spec()))

    def unproject(self, st, size):
        """Picture coordinates to directions.

        Parameters
        ----------
        st : (..., 2) float64
            Picture coordinates, ``[0, 1]^2``.
        size : (int, int)
            ``(width, height)`` of the picture (the AOV normalization needs the aspect).

        Returns
        -------
        dirs : (..., 3) float64
            Unit vectors (OpenCV camera frame), 0 where invalid.
        valid : (...,) bool
        """
        raise NotImplementedError

    def project(self, dirs, size):
        """Directions to picture coordinates.

        Parameters
        ----------
        dirs : (..., 3) float64
            Any length (normalized internally).
        size : (int, int)
            ``(width, height)``.

        Returns
        -------
        st : (..., 2) float64
            Picture coordinates, 0 where invalid.
        valid : (...,) bool
            False where the model does not see the direction or it falls outside ``[0, 1]^2``.
        """
        raise NotImplementedError


class ViewModel(PerspectiveModel):
    """A model that works on AOV-scaled view coordinates ``f``: implement ``_unproject_f`` / ``_project_f``."""

    def fov_type(self) -> str:
        return self.params.get("fov_type", "horizontal")

    def st_to_f(self, st, size):
        st = as_points(st, 2, "st")
        return (2.0 * st - 1.0) * aov_scale(self.fov_type(), size)

    def f_to_st(self, f, size):
        return 0.5 * (f / aov_scale(self.fov_type(), size) + 1.0)

    def unproject(self, st, size):
        f = self.st_to_f(st, size)
        finite = finite_rows(f)
        f = mask_rows(f, finite)
        v, ok = self._unproject_f(f)
        return normalize(v, ok & finite)

    def project(self, dirs, size):
        v = as_points(dirs, 3, "dirs")
        v, ok = normalize(mask_rows(v, finite_rows(v)))
        f, ok2 = self._project_f(v)
        ok = ok & ok2
        st = self.f_to_st(np.where(ok[..., None], f, 0.0), size)
        return _inside(st, ok)

    def _unproject_f(self, f):  # (..., 2) -> ((..., 3) not necessarily unit, valid)
        raise NotImplementedError

    def _project_f(self, v):  # unit (..., 3) -> ((..., 2), valid)
        raise NotImplementedError
