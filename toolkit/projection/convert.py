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
from toolkit.projection.base import _norm, _size, mask_rows, pixel_centres, small_pages
from toolkit.projection.maps import CHUNK_PIXELS, run_chunks
from toolkit.projection.spec import parse_model

__all__ = ["FILTERS", "AA_MAX", "Resampler", "convert_image", "source_coordinates"]

FILTERS = ("nearest", "bilinear", "bicubic", "aa")
#: largest supersampling grid of the ``aa`` filter (n x n samples per output pixel)
AA_MAX = 8


def _wraps(model) -> bool:
    """Whether the input picture wraps around horizontally (a full-longitude equirect)."""
    return model.name == "equirect" and model.params["hfov"] == 360.0


def source_coordinates(from_model, in_size, to_model, out_size, st_out=None, *, threads=None):
    """Input-picture pixel coordinates (cv2 convention, pixel centre = integer) of output points.

    Parameters
    ----------
    from_model, to_model : PerspectiveModel or str
    in_size, out_size : (int, int)
        ``(width, height)`` of the input and output pictures.
    st_out : (..., 2) float64, optional
        Output picture coordinates; default: the output pixel centres ``(H, W, 2)``.
    threads : int, optional
        Chunks computed at once (see :func:`toolkit.projection.maps.run_chunks`); every point is
        computed on its own, so the result does not depend on it.

    Returns
    -------
    xy : (..., 2) float64
        Input pixel coordinates ``(x, y) = st_in * (W_in, H_in) - 0.5``; 0 where invalid.
    valid : (...,) bool
        The output point sees a direction and the input picture shows it.
    """
    src, dst = parse_model(from_model), parse_model(to_model)
    in_size, out_size = _size(in_size), _size(out_size)
    with small_pages():
        return _source_coordinates(src, in_size, dst, out_size, st_out, threads)


def _source_coordinates(src, in_size, dst, out_size, st_out, threads):
    if st_out is None:
        w, h = out_size
        xy = np.empty((h, w, 2))
        ok = np.empty((h, w), dtype=bool)

        def rows(r0, r1):
            xy[r0:r1], ok[r0:r1] = _source_xy(src, in_size, dst, out_size, pixel_centres(out_size, (r0, r1)))

        run_chunks(h, max(1, CHUNK_PIXELS // w), rows, threads)
        return xy, ok
    st = np.asarray(st_out, dtype=np.float64)
    flat = st.reshape(-1, 2)
    xy = np.empty(flat.shape)
    ok = np.empty(flat.shape[0], dtype=bool)

    def points(i0, i1):
        xy[i0:i1], ok[i0:i1] = _source_xy(src, in_size, dst, out_size, flat[i0:i1])

    run_chunks(flat.shape[0], CHUNK_PIXELS, points, threads)
    return xy.reshape(st.shape), ok.reshape(st.shape[:-1])


def _source_xy(src, in_size, dst, out_size, st_out):
    """:func:`source_coordinates` of one chunk of points."""
    dirs, ok = dst.unproject(st_out, out_size)
    st_in, ok2 = src.project(dirs, in_size)
    ok = ok & ok2
    xy = st_in * np.array(in_size, dtype=np.float64) - 0.5
    return mask_rows(xy, ok), ok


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
        with small_pages():
            self._plan()

    def _plan(self):
        filter = self.filter  # noqa: A001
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
        """Per output pixel ``n``: ceil of the largest input-pixel footprint of one output pixel.

        ``np.gradient`` along the output rows and columns, in row chunks with one halo row (the same
        central and one-sided differences as one call on the whole map) on threads.
        """
        wi = self.in_size[0]
        h = xy.shape[0]
        levels = np.empty(xy.shape[:2], dtype=np.int64)

        def rows(r0, r1):
            a, b = max(r0 - 1, 0), min(r1 + 1, h)
            grads = []
            for axis in (0, 1):
                g = np.gradient(xy[a:b] if axis == 0 else xy[r0:r1], axis=axis)
                if axis == 0:
                    g = g[r0 - a:r1 - a]  # drop the halo rows
                if self.wrap:
                    gx = g[..., 0]
                    gx = np.where(gx > wi / 4, gx - wi / 2, np.where(gx < -wi / 4, gx + wi / 2, gx))
                    g = np.stack([gx, g[..., 1]], axis=-1)
                grads.append(_norm(g))  # np.linalg.norm(g, axis=-1), element-wise
            # np.gradient mixes in invalid neighbours at the edge of the valid set: cap by AA_MAX anyway
            foot = np.maximum(grads[0], grads[1])
            foot = np.where(ok[r0:r1] & np.isfinite(foot), foot, 1.0)
            levels[r0:r1] = np.clip(np.ceil(foot - 1e-9), 1, AA_MAX)

        if h < 2:
            np.gradient(xy, axis=0)  # raises as for the whole map
        run_chunks(h, max(1, CHUNK_PIXELS // max(1, xy.shape[1])), rows)
        return levels

    def _plan_aa(self):
        """Per level ``n``: the ``n x n`` sample coordinates (float32) and weights of its pixels.

        The samples are computed in chunks of :data:`~toolkit.projection.maps.CHUNK_PIXELS` points on
        threads and written straight into the float32 plan (no float64 array of every sample).
        """
        w, h = self.out_size
        self.plan = []
        cov = np.zeros((h, w), dtype=np.float32)
        for n in range(1, AA_MAX + 1):
            rows, cols = np.nonzero(self.levels == n)
            if rows.size == 0:
                continue
            offs = (np.arange(n) + 0.5) / n - 0.5
            ox, oy = (o.reshape(1, -1) for o in np.meshgrid(offs, offs))
            mx = np.empty((rows.size, n * n), dtype=np.float32)
            my = np.empty_like(mx)
            weight = np.empty_like(mx)

            def pixels(i0, i1, rows=rows, cols=cols, ox=ox, oy=oy, mx=mx, my=my, weight=weight):
                px = (cols[i0:i1, None] + 0.5 + ox) / w
                py = (rows[i0:i1, None] + 0.5 + oy) / h
                xy, ok = _source_xy(self.src, self.in_size, self.dst, self.out_size, np.stack([px, py], -1))
                xy = self._keep_in_face(xy, 0)
                mx[i0:i1] = xy[..., 0]
                my[i0:i1] = xy[..., 1]
                weight[i0:i1] = ok

            run_chunks(rows.size, max(1, CHUNK_PIXELS // (n * n)), pixels)
            cnt = weight.sum(axis=1)
            cov[rows, cols] = cnt / (n * n)
            self.plan.append((rows, cols, mx, my, weight, cnt))
        self.coverage = cov
        self.valid = cov > 0

    def apply(self, image: np.ndarray) -> np.ndarray:
        """Resample ``image (H_in, W_in[, C])`` to the output model; invalid pixels are 0.

        Returns ``(H_out, W_out[, C])`` float32.
        """
        with small_pages():
            return self._apply(image)

    def _apply(self, image):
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
            out = _remap(img, mx, my, interp, border)  # a fresh float32 array: masked in place
            np.copyto(out, np.float32(0), where=~self.valid[..., None])
        else:
            out = np.zeros((h, w, img.shape[2]), dtype=np.float32)
            flat = out.reshape(h * w, img.shape[2])
            for rows, cols, mx, my, weight, cnt in self.plan:
                idx = rows * w + cols
                # blocks of pixels: the samples of one block stay in the CPU caches between the remap,
                # the weighted sum and the scatter (one remap of every sample would go through memory)
                step = _REMAP_ROWS
                for i0 in range(0, mx.shape[0], step):
                    i1 = min(mx.shape[0], i0 + step)
                    s = _remap(img, mx[i0:i1], my[i0:i1], cv2.INTER_LINEAR, border)  # (B, n*n, C)
                    acc = np.einsum("ijc,ij->ic", s, weight[i0:i1])
                    flat[idx[i0:i1]] = acc / np.maximum(cnt[i0:i1], 1.0)[:, None]
        return out[..., 0] if squeeze else out


#: cv2.remap wants fewer than SHRT_MAX rows and columns
_REMAP_ROWS = 32000


def _remap(img, mx, my, interp, border):
    import cv2

    limit = _REMAP_ROWS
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
    return res[0] if len(res) == 1 else np.concatenate(res, axis=-1)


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
