"""Converting pictures between two perspective models ([F] eq. (26)).

For every output pixel: ``unproject`` with the output model, ``project`` with the input model, sample
the input picture there. Filters: ``nearest``, ``bilinear``, ``bicubic`` (``cv2.remap``) and ``aa``,
which supersamples each output pixel on an ``n x n`` grid with ``n`` from the local derivative of the
map (the number of input pixels one output pixel covers, 1..``AA_MAX``), so minified regions are
averaged instead of aliased. A :class:`Resampler` holds the precomputed sampling so a video reuses it
for every frame. OpenCV is imported here only (it is the resampling backend, passed no state).
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError
from toolkit.projection.base import _size, pixel_centres
from toolkit.projection.spec import parse_model

__all__ = ["FILTERS", "AA_MAX", "Resampler", "convert_image", "source_coordinates"]

FILTERS = ("nearest", "bilinear", "bicubic", "aa")
#: largest supersampling grid of the ``aa`` filter (n x n samples per output pixel)
AA_MAX = 8


def _wraps(model) -> bool:
    """Whether the input picture wraps around horizontally (a full-longitude equirect)."""
    return model.name == "equirect" and model.params["hfov"] == 360.0


def source_coordinates(from_model, in_size, to_model, out_size, st_out=None):
    """Input-picture pixel coordinates (cv2 convention, pixel centre = integer) of output points.

    Parameters
    ----------
    from_model, to_model : PerspectiveModel or str
    in_size, out_size : (int, int)
        ``(width, height)`` of the input and output pictures.
    st_out : (..., 2) float64, optional
        Output picture coordinates; default: the output pixel centres ``(H, W, 2)``.

    Returns
    -------
    xy : (..., 2) float64
        Input pixel coordinates ``(x, y) = st_in * (W_in, H_in) - 0.5``; 0 where invalid.
    valid : (...,) bool
        The output point sees a direction and the input picture shows it.
    """
    src, dst = parse_model(from_model), parse_model(to_model)
    wi, hi = _size(in_size)
    if st_out is None:
        st_out = pixel_centres(out_size)
    dirs, ok = dst.unproject(st_out, out_size)
    st_in, ok2 = src.project(dirs, in_size)
    ok = ok & ok2
    xy = st_in * np.array([wi, hi], dtype=np.float64) - 0.5
    return np.where(ok[..., None], xy, 0.0), ok


class Resampler:
    """Precomputed sampling from an input model/size to an output model/size.

    Parameters
    ----------
    from_model, to_model : PerspectiveModel or str
    in_size, out_size : (int, int)
        ``(width, height)``.
    filter : str
        One of :data:`FILTERS`.
    """

    def __init__(self, from_model, in_size, to_model, out_size, filter="bilinear"):  # noqa: A002
        if filter not in FILTERS:
            raise InputError(f"filter={filter!r} unknown (allowed: {', '.join(FILTERS)})")
        self.src, self.dst = parse_model(from_model), parse_model(to_model)
        self.in_size, self.out_size = _size(in_size), _size(out_size)
        self.filter = filter
        self.wrap = _wraps(self.src)
        xy, ok = source_coordinates(self.src, self.in_size, self.dst, self.out_size)
        xy = self._keep_in_face(xy, 1 if filter == "bicubic" else 0)
        self.valid = ok
        if filter != "aa":
            self.maps = [(xy[..., 0].astype(np.float32), xy[..., 1].astype(np.float32))]
            self.coverage = ok.astype(np.float32)
            return
        self.levels = self._aa_levels(xy, ok)
        self._plan_aa()

    def _keep_in_face(self, xy, margin):
        """For a cube-map input, keep the filter footprint on the sample's own face.

        Neighbouring strips of a c6x1 picture are not neighbouring cube faces: a bilinear (bicubic)
        tap across a strip edge would blend in an unrelated face. The coordinates are clamped to the
        face's pixels (less ``margin`` pixels for the 4x4 bicubic kernel): the edge pixel is repeated.
        """
        if self.src.name != "cubemap":
            return xy
        wi = self.in_size[0]
        fw = wi / 6.0
        face = np.clip(np.floor((xy[..., 0] + 0.5) / fw), 0, 5)
        lo = np.ceil(face * fw - 1e-9) + margin
        hi = np.floor((face + 1) * fw - 1e-9) - 1 - margin
        x = np.clip(xy[..., 0], lo, np.maximum(hi, lo))
        return np.stack([x, xy[..., 1]], axis=-1)

    def _aa_levels(self, xy, ok):
        """Per output pixel ``n``: ceil of the largest input-pixel footprint of one output pixel."""
        wi = self.in_size[0]
        grads = []
        for axis in (0, 1):
            g = np.gradient(xy, axis=axis)  # (H, W, 2) derivative along output rows / columns
            if self.wrap:
                gx = g[..., 0]
                gx = np.where(gx > wi / 4, gx - wi / 2, np.where(gx < -wi / 4, gx + wi / 2, gx))
                g = np.stack([gx, g[..., 1]], axis=-1)
            grads.append(np.linalg.norm(g, axis=-1))
        # np.gradient mixes in invalid neighbours at the edge of the valid set: cap by AA_MAX anyway
        foot = np.maximum(grads[0], grads[1])
        foot = np.where(ok & np.isfinite(foot), foot, 1.0)
        return np.clip(np.ceil(foot - 1e-9), 1, AA_MAX).astype(np.int64)

    def _plan_aa(self):
        w, h = self.out_size
        self.plan = []
        cov = np.zeros((h, w), dtype=np.float32)
        for n in range(1, AA_MAX + 1):
            rows, cols = np.nonzero(self.levels == n)
            if rows.size == 0:
                continue
            offs = (np.arange(n) + 0.5) / n - 0.5
            ox, oy = np.meshgrid(offs, offs)
            px = (cols[:, None] + 0.5 + ox.reshape(1, -1)) / w
            py = (rows[:, None] + 0.5 + oy.reshape(1, -1)) / h
            xy, ok = source_coordinates(self.src, self.in_size, self.dst, self.out_size, np.stack([px, py], -1))
            xy = self._keep_in_face(xy, 0)
            weight = ok.astype(np.float32)
            cnt = weight.sum(axis=1)
            cov[rows, cols] = cnt / (n * n)
            self.plan.append((rows, cols, xy[..., 0].astype(np.float32), xy[..., 1].astype(np.float32), weight, cnt))
        self.coverage = cov
        self.valid = cov > 0

    def apply(self, image: np.ndarray) -> np.ndarray:
        """Resample ``image (H_in, W_in[, C])`` to the output model; invalid pixels are 0.

        Returns ``(H_out, W_out[, C])`` float32.
        """
        import cv2

        img = np.asarray(image, dtype=np.float32)
        hi, wi = img.shape[:2]
        if (wi, hi) != self.in_size:
            raise InputError(f"picture is {wi}x{hi}, the resampler was made for {self.in_size[0]}x{self.in_size[1]}")
        squeeze = img.ndim == 2
        if squeeze:
            img = img[..., None]
        border = cv2.BORDER_WRAP if self.wrap else cv2.BORDER_REPLICATE
        w, h = self.out_size
        if self.filter != "aa":
            interp = {"nearest": cv2.INTER_NEAREST, "bilinear": cv2.INTER_LINEAR, "bicubic": cv2.INTER_CUBIC}[self.filter]
            mx, my = self.maps[0]
            out = _remap(img, mx, my, interp, border)
            out = np.where(self.valid[..., None], out, 0.0).astype(np.float32)
        else:
            out = np.zeros((h, w, img.shape[2]), dtype=np.float32)
            for rows, cols, mx, my, weight, cnt in self.plan:
                s = _remap(img, mx, my, cv2.INTER_LINEAR, border)  # (N, n*n, C)
                acc = np.einsum("ijc,ij->ic", s, weight)
                out[rows, cols] = acc / np.maximum(cnt, 1.0)[:, None]
        return out[..., 0] if squeeze else out


def _remap(img, mx, my, interp, border):
    import cv2

    limit = 32000  # cv2.remap wants fewer than SHRT_MAX rows and columns
    if mx.shape[0] > limit:
        return np.concatenate([_remap(img, mx[i:i + limit], my[i:i + limit], interp, border)
                               for i in range(0, mx.shape[0], limit)], axis=0)
    chans = img.shape[2]
    res = []
    for c0 in range(0, chans, 4):  # cv2.remap handles up to 4 channels at once
        part = np.ascontiguousarray(img[..., c0:c0 + 4])
        r = cv2.remap(part, mx, my, interpolation=interp, borderMode=border)
        if r.ndim == mx.ndim:
            r = r[..., None]
        res.append(r)
    return np.concatenate(res, axis=-1)


def convert_image(image, from_model, to_model, size, filter="bilinear"):  # noqa: A002
    """Convert a picture between two models.

    Parameters
    ----------
    image : (H_in, W_in[, C]) float32
    from_model, to_model : PerspectiveModel or str
    size : (int, int)
        Output ``(width, height)``.
    filter : str
        ``nearest``, ``bilinear``, ``bicubic`` or ``aa``.

    Returns
    -------
    out : (H, W[, C]) float32
        0 where the output pixel has no source.
    coverage : (H, W) float32
        Fraction of the pixel that has a source (0/1 except with ``aa``).
    """
    img = np.asarray(image)
    rs = Resampler(from_model, (img.shape[1], img.shape[0]), to_model, size, filter)
    return rs.apply(img), rs.coverage
