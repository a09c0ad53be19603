"""CPU-side packing and dispatch planning of the GL rasterizer (:class:`toolkit.raster.gl_raster.Rasterizer`).

- :func:`pack_primitives`: float64 :class:`~toolkit.raster.primitives.Primitives` to the
  ``(P, PRIM_NQ, 4) float32`` records that ``shaders/raster/fragment.glsl`` reads (layout there),
  in blocks of :data:`PACK_ROWS`;
- :func:`pack_materials`: ``(M, 5, 4) float32`` material records and the concatenated float32
  texture data; :func:`pack_lights`: ``(L, 3, 4) float32`` light records, positions relative to the
  eye (subtracted in float64);
- :func:`raster_plan`: the raster dispatches of one frame, each fine tile's list in chunks, the last
  one by the smallest program of :data:`CHUNK_SIZES` that holds it; entries ``(E, 4) int32``.

No GL here: every function is numpy only.
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import InputError
from toolkit.raster.steps import tie_break
from toolkit.shading.lighting import LIGHT_CODES, REFLECTION_CODES

PRIM_NQ = 16
#: the programs for a list's last chunk (and CHUNK): a padded position costs as much as a primitive,
#: so the last chunk takes the smallest that holds it. 12 and 24 besides 4, 8, 16: the padded pairs
#: of the benchmark frames went from 16% to 8% over the listed pairs (mirror dome) and from 38% to 17%
#: (fisheye); 1, 2 and 3 (most fine tiles hold one to three entries): list walk 239 -> 218 ms (demo)
#: and 62 -> 54 ms (large triangles), fisheye 1280x720, the same frames bit for bit
CHUNK_SIZES = (1, 2, 3, 4, 8, 12, 16, 24)
PACK_ROWS = 4096  # primitives per packing block (a 1 MB block of records stays in cache)


def _constant(a: np.ndarray) -> bool:
    """``a`` is one value broadcast over its shape (every stride 0)."""
    return a.size > 0 and all(st == 0 for st in a.strides)


def _zero_broadcast(a: np.ndarray) -> bool:
    """``a`` is one zero broadcast over its shape (every stride 0), as the unused fields of
    :func:`toolkit.raster.primitives._empty` with ``lazy``."""
    return _constant(a) and not a.flat[0]


def pack_primitives(prims, out: np.ndarray | None = None) -> np.ndarray:
    """``(P, 16, 4) float32`` records read by ``shaders/raster/fragment.glsl`` (layout there).

    ``out``: an array of at least ``P`` records to fill (the rasterizer keeps one between frames: no
    fresh 12 MB per frame); returned as ``out[:P]``. Filled in blocks of :data:`PACK_ROWS` primitives.
    """
    P = len(prims)
    if out is None or len(out) < P:
        out = np.empty((P, PRIM_NQ, 4), dtype=np.float32)
    if hasattr(prims, "parts"):  # JoinedPrimitives: each part into its rows, nothing joined
        a = 0
        for part in prims.parts:
            pack_primitives(part, out[a:a + len(part)])
            a += len(part)
        return out[:P]
    q_all = out[:P]
    bits = np.array([1 << 6, 1 << 7, 1 << 8])
    # the fields a part holds as a broadcast zero (a particle's normals, uvs, tangents ...): the records
    # are zeroed once (a memset) and those fields not copied (a strided copy a field and block otherwise)
    zero = {k for k in ("n", "elen", "det", "width", "radius", "normal", "uv", "tangent")
            if _zero_broadcast(getattr(prims, k))}
    if zero:
        q_all[:] = 0.0
    kind = prims.kind
    sprites = P > 0 and _constant(kind) and int(kind.flat[0]) != 0  # one kind, not triangles
    for a in range(0, P, PACK_ROWS):
        b = min(a + PACK_ROWS, P)
        q = q_all[a:b]
        q[:, 0] = prims.cap[a:b]
        if "n" not in zero:
            q[:, 1:4, :3] = prims.n[a:b]
        if "elen" not in zero:
            q[:, 1:4, 3] = prims.elen[a:b]
        if "det" not in zero:
            q[:, 4, 0] = prims.det[a:b]
        q[:, 4, 1], q[:, 4, 2], q[:, 4, 3] = prims.rmin[a:b], prims.rmax[a:b], prims.kind[a:b]
        # bit k: triangle edge k ramped (boundary), clear: internal, hard; bit k + 3: fold; bit k + 6: the
        # tie-break of the float32 edge normal (steps.tie_break), constant per primitive, so not per pixel
        # (read for triangles only: clear on lines and particles, not computed for a part of them alone)
        if sprites:
            q[:, 5, 0] = prims.soft[a:b]
        else:
            q[:, 5, 0] = prims.soft[a:b] + (tie_break(q[:, 1:4, :3]) @ bits) * (kind[a:b] == 0)
        for k, c in (("width", 1), ("radius", 2)):
            if k not in zero:
                q[:, 5, c] = getattr(prims, k)[a:b]
        q[:, 5, 3] = prims.flags[a:b]
        q[:, 6, :3], q[:, 6, 3] = prims.pos[a:b, 0], prims.material[a:b]
        if not sprites and "n" not in zero:
            # triangles: row 6.xyz the cosines between the edges' unit normals (n1.n2, n2.n3, n3.n1) that the
            # corner model reads (fragments.overlap_coverage), not the first vertex (lines, particles read it)
            t = kind[a:b] == 0
            nb = prims.n[a:b]
            cos = np.stack([np.einsum("ij,ij->i", nb[:, 0], nb[:, 1]), np.einsum("ij,ij->i", nb[:, 1], nb[:, 2]),
                            np.einsum("ij,ij->i", nb[:, 2], nb[:, 0])], axis=1)
            q[:, 6, :3] = np.where(t[:, None], cos, q[:, 6, :3])
        q[:, 7, :3] = prims.pos[a:b, 1]
        s = np.sqrt(np.maximum(1.0 - prims.cap[a:b, 3] ** 2, 0.0))
        q[:, 7, 3] = 1.0 / np.maximum(s, 1e-12)  # 1 / sin(cap radius)
        q[:, 8:11, :3] = prims.color[a:b]
        if "normal" not in zero:
            q[:, 11:14, :3] = prims.normal[a:b]
        if "uv" not in zero:
            q[:, 8:14, 3] = prims.uv[a:b].reshape(b - a, 6)
        if "tangent" not in zero:
            q[:, 14:16, :3] = prims.tangent[a:b]
        if not zero:
            q[:, 14:16, 3] = 0.0
    return q_all


def raster_plan(counts: np.ndarray, chunk: int = 16, live: np.ndarray | None = None) -> tuple[list, int]:
    """The raster dispatches of one frame: ``([(program chunk, entries (E, 4) int32), ...], state slots)``.

    Tile ``t``'s list of ``counts[t]`` entries goes in chunks of ``chunk`` and a last one of one of
    :data:`CHUNK_SIZES` below ``chunk``, or ``chunk``, entries (the smallest that holds the rest); an
    entry is ``(tile, state slot, first entry, n | last << 16)``: the chunk's ``n`` entries from
    ``first``, ``last`` on the tile's final chunk, the slot numbering the tiles of more than one chunk.
    Dispatches run in list order: the k-th chunks of every tile after the (k-1)-th. Program chunk 0:
    the empty tiles (cleared); ``live (T,) bool``: the tiles that may need it (the rasterizer passes
    those with a valid pixel that the previous frame wrote; the others are clear already).
    """
    counts = np.asarray(counts, dtype=np.int64)
    n_chunks = -(-counts // chunk)
    multi = np.flatnonzero(n_chunks > 1)
    slot = np.full(len(counts), -1, np.int64)
    slot[multi] = np.arange(len(multi))
    sizes = np.array([s for s in CHUNK_SIZES if s < chunk] + [chunk], np.int64)
    plan = []
    empty = np.flatnonzero((counts == 0) if live is None else (counts == 0) & live)
    if len(empty):
        plan.append((0, np.stack([empty, slot[empty], np.zeros_like(empty), np.full_like(empty, 1 << 16)],
                                 axis=1).astype(np.int32)))
    for k in range(int(n_chunks.max(initial=0))):
        t = np.flatnonzero(n_chunks > k)
        n = np.minimum(counts[t] - k * chunk, chunk)
        last = (n_chunks[t] == k + 1).astype(np.int64)
        size = sizes[np.searchsorted(sizes, n)]  # the smallest program that holds the chunk
        for sz in np.unique(size):
            sel = size == sz
            tt = t[sel]
            ent = np.stack([tt, slot[tt], np.full_like(tt, k * chunk), n[sel] | (last[sel] << 16)], axis=1)
            plan.append((int(sz), ent.astype(np.int32)))
    return plan, len(multi)


def pack_materials(materials, textures=None) -> tuple[np.ndarray, np.ndarray]:
    """``(M, 5, 4) float32`` material records and the concatenated float32 texture data;
    ``textures``: :func:`pack_textures` of the same materials, if the caller holds it."""
    table, data = pack_textures(materials) if textures is None else textures
    recs = np.zeros((max(len(materials), 1), 5, 4), dtype=np.float32)
    ints = recs.view(np.int32)
    for i, m in enumerate(materials):
        recs[i, 0, :3], recs[i, 0, 3] = m.ka, m.shininess
        recs[i, 1, :3], recs[i, 1, 3] = m.kd, REFLECTION_CODES[m.reflection]
        recs[i, 2, :3], recs[i, 2, 3] = m.ks, m.bump_scale
        for row in (3, 4):
            if table[i][row - 3] is not None:
                ints[i, row] = table[i][row - 3]
    return recs, data


def pack_textures(materials) -> tuple[list, np.ndarray]:
    """The materials' textures and bump maps as one float32 array (a zero first, two zeros last: a
    texel's three reads stay inside the data at the last one-channel texel) and per material the
    ``(offset, width, height, channels)`` of each (None: none)."""
    data = [np.zeros(1, np.float32)]
    off = 1
    table = []
    for i, m in enumerate(materials):
        row = []
        for tex in (m.texture, m.bump):
            if tex is None:
                row.append(None)
                continue
            t = np.asarray(tex, dtype=np.float32)
            ch = 1 if t.ndim == 2 else t.shape[2]
            if ch not in (1, 3):
                raise InputError(f"material {i}: texture has {ch} channels (allowed: 1 or 3)")
            row.append((off, t.shape[1], t.shape[0], ch))
            data.append(t.ravel())
            off += t.size
        table.append(row)
    data.append(np.zeros(2, np.float32))
    return table, np.concatenate(data)


class TextureCache:
    """The packed textures of the last frame's materials and the GL buffer holding them, kept while the
    materials show the same texture arrays: a 2048 x 2048 texture was converted, concatenated and
    uploaded every frame (+70 ms a frame on the 2-core VM). Arrays that cannot change in place
    (read-only: :class:`toolkit.raster.scene.Material` stores its textures so) are matched by identity;
    a writeable one (assigned after the material was made) is compared by content with a copy."""

    def __init__(self):
        self.key = None
        self.copies = []
        self.textures = None
        self.uploaded = None  # the buffer the data was last written to
        self._hold = []  # the arrays the key names by id: held, so that no new array takes their id

    @staticmethod
    def _key(materials):
        return tuple((id(t), None if t is None else np.shape(t)) for m in materials for t in (m.texture, m.bump))

    @staticmethod
    def _changeable(t) -> bool:
        return t is not None and (not isinstance(t, np.ndarray) or t.flags.writeable)

    def get(self, materials):
        """:func:`pack_textures` of ``materials``, and whether it is the one packed last time."""
        key = self._key(materials)
        arrays = [t for m in materials for t in (m.texture, m.bump)]
        if key == self.key and all(
                (c is None and not self._changeable(a)) or (c is not None and np.array_equal(a, c))
                for a, c in zip(arrays, self.copies)):
            return self.textures, True
        self.textures = pack_textures(materials)
        self.key = key
        # per array: None where it cannot change in place (read-only), else a copy to compare with
        self.copies = [np.array(t, copy=True) if self._changeable(t) else None for t in arrays]
        self._hold = arrays
        self.uploaded = None
        return self.textures, False


def pack_lights(lights, eye) -> np.ndarray:
    """``(L, 3, 4) float32`` light records, positions relative to the eye (subtracted in float64)."""
    recs = np.zeros((max(len(lights), 1), 3, 4), dtype=np.float64)
    for i, li in enumerate(lights):
        d = np.asarray(li.direction, dtype=np.float64)
        d = d / max(np.linalg.norm(d), 1e-300)
        recs[i, 0, :3], recs[i, 0, 3] = np.asarray(li.position, dtype=np.float64) - eye, LIGHT_CODES[li.kind]
        recs[i, 1, :3], recs[i, 1, 3] = d, np.cos(np.radians(li.outer_deg))
        recs[i, 2, :3], recs[i, 2, 3] = li.color, np.cos(np.radians(li.inner_deg))
    return recs.astype(np.float32)
