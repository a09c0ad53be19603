"""Triangle setup on the GPU: the per-frame work of :func:`toolkit.raster.primitives.build_primitives`
for the meshes whose material needs no lighting on the CPU (``unlit`` and ``phong``), in two compute
passes (``shaders/raster/setup_tri.comp``, ``setup_soft.comp``), the same formulas in float64.

Per frame only the eye-relative vertices go up (``V - eye``, subtracted in float64 on the CPU: nothing is
lost far from the origin) and the binning records and per-face states come back (20 bytes a face).
What does not depend on the eye is uploaded once per mesh content (:class:`_Static`): the faces, the
edge adjacency (:func:`toolkit.raster.topology._topology`), the attribute rows 8-15 of the records in
the stored winding (colours times the material colour, normals, uvs, tangents).

The records stay in the meshes' face order, culled faces included (their lists never name them), not
sorted front to back: the depth mode does not need the sort (its result depends on the order only
where two fragments tie exactly in depth), and the fold edges that depend on it compare the two faces'
sort keys (centroid distance, ties by face index), as the CPU's stable sort orders them. The
front-to-back and sum modes need the sorted order (the accumulation; which fragment's material lights
a pixel) and keep the CPU setup.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from toolkit.gl import buffer_texture, load_shader
from toolkit.gl.shaders import context_programs
from toolkit.raster.primitives import FLAG_BUMP, FLAG_NORMAL, FLAG_TEXTURE, _tangents
from toolkit.raster.topology import mesh_auto_cull, mesh_topology

GPU_SHADINGS = ("unlit", "phong")  # flat and gouraud are lit per face / per vertex on the CPU
ATTR_ROWS = 8  # record rows 8-15


def gpu_meshes(scene) -> list[int]:
    """Indices of the meshes of ``scene`` that the GPU sets up (non-empty, ``unlit`` or ``phong``)."""
    return [i for i, m in enumerate(scene.meshes)
            if len(m.faces) and scene.materials[m.material].shading in GPU_SHADINGS]


def mesh_flags(mesh, mat) -> tuple[int, bool, bool]:
    """``(flags, uses uvs, face normals)`` of a mesh as :func:`build_primitives` sets them."""
    flags = FLAG_NORMAL if mat.shading == "phong" else 0
    uv = mesh.uvs is not None and (mat.texture is not None or mat.bump is not None)
    if uv and mat.texture is not None:
        flags |= FLAG_TEXTURE
    if uv and mat.bump is not None and flags & FLAG_NORMAL:
        flags |= FLAG_BUMP
    return flags, uv, bool(flags & FLAG_NORMAL) and mesh.normals is None


def attribute_rows(mesh, mat) -> np.ndarray:
    """``(F, 8, 4) float32``: record rows 8-15 of every face in the stored winding (see
    :func:`toolkit.raster.dispatch.pack_primitives`)."""
    faces = np.asarray(mesh.faces, dtype=np.int64)
    F = len(faces)
    flags, uv, face_normal = mesh_flags(mesh, mat)
    out = np.zeros((F, ATTR_ROWS, 4), np.float32)
    base = np.asarray(mat.color, dtype=np.float64)
    if mesh.colors is not None:
        out[:, 0:3, :3] = np.asarray(mesh.colors, dtype=np.float64)[faces] * base
    else:
        out[:, 0:3, :3] = base
    world = np.asarray(mesh.vertices, dtype=np.float64)[faces]
    if flags & FLAG_NORMAL:
        if face_normal:
            out[:, 3:6, :3] = np.cross(world[:, 1] - world[:, 0], world[:, 2] - world[:, 0])[:, None]
        else:
            out[:, 3:6, :3] = np.asarray(mesh.normals, dtype=np.float64)[faces]
    if uv:
        uvs = np.asarray(mesh.uvs, dtype=np.float64)[faces]
        out[:, 0:6, 3] = uvs.reshape(F, 6)
        if flags & FLAG_BUMP:
            out[:, 6:8, :3] = _tangents(world, uvs)
    return out


@dataclasses.dataclass
class _Static:
    """What one set of meshes uploads once: faces, adjacency codes, attribute rows, per-face meta."""

    token: tuple
    codes: list  # the adjacency arrays the token names by id: held, so that no new array takes their id
    checks: list  # (k, attribute name, copy): the k-th mesh's array now must equal the copy (each frame)
    n_faces: int
    n_verts: int
    vert_off: list
    flags: int
    bufs: dict
    meta: np.ndarray  # (F,) int32 as uploaded without cull bits
    face_off: list  # the first face of each mesh
    cull: object = False  # the per-face cull bits in the meta buffer now: False (none) or the (F,) mask

    def release(self):
        for b in self.bufs.values():
            b.release()


#: with back faces culled, set up only the faces a winding pass kept (about half): benchmark mirror-dome
#: frame, 31.6 -> 28.8 ms of setup (interleaved, a slow phase of the VM); records bit-identical
COMPACT_CULL = True


class GpuTriangleSetup:
    """The two setup passes and the static per-mesh buffers of one GL context."""

    def __init__(self, ctx, buffer_textures: bool | None = None):
        self.ctx = ctx
        if buffer_textures is None:
            buffer_textures = buffer_texture.available(ctx)
        # both passes read their per-face inputs through buffer textures where the context has them
        self._btex = ({k: buffer_texture.BufferTexture(ctx, f) for k, f in
                       (("rel", "rg32ui"), ("faces", "r32i"), ("code", "r32i"), ("state", "r32i"), ("key", "rg32ui"),
                        ("attr", "rgba32f"), ("meta", "r32i"), ("prim", "rgba32f"))} if buffer_textures else None)
        self._programs: dict = context_programs(ctx)  # shared with the context's other setups
        self._tex = False  # this frame reads through the buffer textures (set per frame in run)
        self._static: _Static | None = None
        self._frame: dict = {}
        self._rel = np.zeros((0, 3))

    # -- static part ----------------------------------------------------------------------------------
    def _token(self, scene, idx):
        parts = []
        for i in idx:
            m = scene.meshes[i]
            mat = scene.materials[m.material]
            code = mesh_topology(m)[2]  # identity changes with the faces' or the (source) vertices' content
            parts.append((id(code), m.material, tuple(mat.color), mat.shading, mat.texture is not None,
                          mat.bump is not None, m.colors is None, m.normals is None, m.uvs is None))
        return tuple(parts)

    def _still_valid(self, token, scene, idx) -> bool:
        """The uploaded buffers hold this frame's meshes: the same topology (the token) and attribute
        arrays equal to the copies taken at upload, compared by content whether the arrays are the same
        objects changed in place or new ones (another scene of the same geometry, a moved copy)."""
        s = self._static
        if s is None or s.token != token:
            return False
        for k, name, c in s.checks:
            a = getattr(scene.meshes[idx[k]], name)
            if a is None or a.shape != c.shape or not np.array_equal(a, c):
                return False
        return True

    def _prepare(self, scene, idx) -> _Static:
        token = self._token(scene, idx)
        if self._still_valid(token, scene, idx):
            return self._static
        if self._static is not None:
            self._static.release()
        faces, codes, attrs, metas, checks, vert_off, face_off = [], [], [], [], [], [], []
        f0 = v0 = 0
        flags_all = 0
        for k, i in enumerate(idx):
            m = scene.meshes[i]
            mat = scene.materials[m.material]
            f = np.asarray(m.faces, dtype=np.int64)
            code = mesh_topology(m)[2].reshape(-1)
            faces.append(f + v0)
            codes.append(np.where(code >= 0, code + 2 * f0, -2))
            attrs.append(attribute_rows(m, mat))
            flags, _, face_normal = mesh_flags(m, mat)
            flags_all |= flags
            metas.append(np.full(len(f), m.material | (flags << 16) | (int(face_normal) << 24), np.int64))
            world_rows = bool(flags & FLAG_NORMAL) and (face_normal or bool(flags & FLAG_BUMP))
            for name in ("colors", "normals", "uvs") + (("vertices",) if world_rows else ()):
                # the rows made from world positions (face normals, bump tangents): a moved copy keeps
                # its source's topology (the token), so its vertices are compared too
                a = getattr(m, name)
                if a is not None:
                    checks.append((k, name, np.array(a, copy=True)))
            vert_off.append(v0)
            face_off.append(f0)
            f0 += len(f)
            v0 += len(m.vertices)
        ctx = self.ctx
        meta = np.concatenate(metas).astype(np.int32)
        bufs = {"faces": ctx.buffer(np.concatenate(faces).astype(np.int32).tobytes()),
                "code": ctx.buffer(np.concatenate(codes).astype(np.int32).tobytes()),
                "attr": ctx.buffer(np.concatenate(attrs).tobytes()),
                "meta": ctx.buffer(meta.tobytes()),
                "rel": ctx.buffer(reserve=max(24 * v0, 16)),
                "state": ctx.buffer(reserve=max(4 * f0, 16)),
                "key": ctx.buffer(reserve=max(8 * f0, 16)),
                "capsin": ctx.buffer(reserve=max(4 * f0, 16)),
                "kept": ctx.buffer(reserve=4 * (f0 + 1))}  # count, then the faces kept by the winding pass
        held = [mesh_topology(scene.meshes[i])[2] for i in idx]
        self._static = _Static(token, held, checks, f0, v0, vert_off, flags_all, bufs, meta, face_off)
        self._rel = np.empty((v0, 3))
        return self._static

    # -- per frame --------------------------------------------------------------------------------------
    def _cull_bits(self, scene, idx, st, eye, cull_back):
        """The frame's culling as the shader's uniform (True: every face) and the meta buffer's per-face
        bit 25 (``cull_back="auto"`` with some parts culled and others not: the mask of
        :func:`toolkit.raster.topology.auto_cull` per mesh). The meta buffer is written again only when
        the mask changes (the eye crossed into or out of a part)."""
        if isinstance(cull_back, str):
            per = [mesh_auto_cull(scene.meshes[i], eye) for i in idx]
            if all(c is True for c in per):
                cull_back, mask = True, False
            elif all(c is False for c in per):
                cull_back, mask = False, False
            else:
                mask = np.zeros(st.n_faces, bool)
                for c, i, f0 in zip(per, idx, st.face_off):
                    mask[f0:f0 + len(scene.meshes[i].faces)] = c
                cull_back = False
        else:
            mask = False
        same = (mask is False and st.cull is False) or (
            mask is not False and st.cull is not False and np.array_equal(mask, st.cull))
        if not same:
            st.bufs["meta"].write((st.meta | (mask.astype(np.int32) << 25) if mask is not False else st.meta).tobytes())
            st.cull = mask
        return bool(cull_back), mask is not False

    def run(self, scene, eye, prim_buf, pbin_buf, *, cull_back="auto", idx=None, other_flags: int = 0):
        """Set up the meshes ``idx`` (default :func:`gpu_meshes`) seen from ``eye (3,)`` into the first
        ``F`` records of ``prim_buf`` and binning records of ``pbin_buf`` (both large enough).
        ``other_flags``: the attribute flags of the frame's other primitives; where neither they nor
        these meshes need normals or uvs, rows 11-15 are not written (nothing reads them).

        Returns ``(F, pbin (F, 4) float32, drawn (F,) bool, flags, b (F,) float64)``: the binning
        records (cap axis, cap angle ``b``) come back for the coarse binning on the CPU (``b`` is
        computed there, in float64, and written back); ``drawn`` marks the faces kept (not culled nor
        degenerate); ``flags`` the union of the meshes' attribute flags.
        """
        idx = gpu_meshes(scene) if idx is None else idx
        st = self._prepare(scene, idx)
        F = st.n_faces
        if F == 0:
            return 0, np.zeros((0, 4), np.float32), np.zeros(0, bool), 0, np.zeros(0)
        eye = np.asarray(eye, dtype=np.float64).reshape(3)
        cull_back, some = self._cull_bits(scene, idx, st, eye, cull_back)
        rel = self._rel
        for i, v0 in zip(idx, st.vert_off):
            v = scene.meshes[i].vertices
            np.subtract(v, eye, out=rel[v0:v0 + len(v)])  # in float64, before anything goes to float32
        b = st.bufs
        b["rel"].write(rel.tobytes())
        for binding, buf in ((0, b["rel"]), (1, b["faces"]), (2, prim_buf), (3, b["code"]), (4, pbin_buf),
                             (5, b["state"]), (6, b["key"]), (7, b["attr"]), (8, b["meta"]), (9, b["capsin"]),
                             (10, b["kept"])):
            buf.bind_to_storage_buffer(binding)
        fit = lambda buf, f: buffer_texture.fits(self.ctx, buf, f)  # noqa: E731
        self._tex = (self._btex is not None and fit(b["rel"], "rg32ui") and fit(prim_buf, "rgba32f")
                     and fit(b["attr"], "rgba32f") and fit(b["code"], "r32i") and fit(b["faces"], "r32i"))
        if self._tex:  # units as in setup_tri.comp
            self._btex["rel"].bind(b["rel"], 0)
            self._btex["faces"].bind(b["faces"], 1)
        groups = -(-F // 64)
        all_rows = int(bool(st.flags or other_flags))
        if (cull_back or some) and COMPACT_CULL:
            # the winding pass lists the faces kept, the float64 setup runs on those only (about half)
            b["kept"].write(np.zeros(1, np.int32).tobytes())
            _uniforms(self._program("cull"), n_faces=F, cull_back=int(cull_back))
            self._program("cull").run(groups)
            self.ctx.memory_barrier()
            kept = int(np.frombuffer(b["kept"].read(size=4), dtype=np.int32)[0])
            if kept:
                _uniforms(self._program("tri_kept"), n_faces=F, cull_back=int(cull_back))
                self._program("tri_kept").run(-(-kept // 64))
                self.ctx.memory_barrier()
                self._bind_soft(b, prim_buf)
                _uniforms(self._program("soft_kept"), n_faces=F, all_rows=all_rows)
                self._program("soft_kept").run(-(-kept // 64))
                self.ctx.memory_barrier()
        else:
            _uniforms(self._program("tri"), n_faces=F, cull_back=int(bool(cull_back)))
            self._program("tri").run(groups)
            self.ctx.memory_barrier()
            self._bind_soft(b, prim_buf)
            _uniforms(self._program("soft"), n_faces=F, all_rows=all_rows)
            self._program("soft").run(groups)
            self.ctx.memory_barrier()
        pbin = np.frombuffer(pbin_buf.read(size=16 * F), dtype=np.float32).reshape(F, 4).copy()
        sn = np.frombuffer(b["capsin"].read(size=4 * F), dtype=np.float32).astype(np.float64)
        drawn = (np.frombuffer(b["state"].read(size=4 * F), dtype=np.int32) & 1).astype(bool)
        # the cap angle: float64 atan2 of the float32 sine and cosine (relative error ~1e-7), widened
        # by 1e-6 relative so that it is never below the float64 angle (conservative binning)
        bcap = np.arctan2(sn, pbin[:, 3].astype(np.float64))
        bcap *= 1.0 + 1e-6
        bcap += 1e-9
        np.minimum(bcap, np.pi, out=bcap)
        pbin[:, 3] = bcap
        pbin_buf.write(pbin.tobytes())
        return F, pbin, drawn, st.flags, bcap

    def _program(self, name: str):
        """The passes, compiled on first use: "tri" and "soft" (one invocation per face), "cull" (the
        winding pass), "tri_kept" and "soft_kept" (one invocation per kept face); reading through the
        buffer textures when this frame's buffers fit in them (``self._tex``)."""
        key = ("gpu_setup", name, self._tex)
        if key not in self._programs:
            tex = {"TEXFETCH": int(self._tex)}
            src, extra = {"tri": ("setup_tri", {}), "soft": ("setup_soft", {}),
                          "cull": ("setup_tri", {"COMPACT": 1, "PASS": 0}),
                          "tri_kept": ("setup_tri", {"COMPACT": 1, "PASS": 1}),
                          "soft_kept": ("setup_soft", {"COMPACT": 1})}[name]
            self._programs[key] = load_shader(self.ctx, f"raster/{src}.comp", {**extra, **tex})
        return self._programs[key]

    def _bind_soft(self, b, prim_buf):
        if self._tex:  # units as in setup_soft.comp
            for name, buf, unit in (("code", b["code"], 0), ("state", b["state"], 1), ("key", b["key"], 2),
                                    ("attr", b["attr"], 3), ("meta", b["meta"], 4), ("prim", prim_buf, 5)):
                self._btex[name].bind(buf, unit)

    def release(self):
        if self._static is not None:
            self._static.release()
            self._static = None
        self._programs = {}  # the programs belong to the context (context_programs)
        for t in (self._btex or {}).values():
            t.release()
        self._btex = None


def _uniforms(prog, **values):
    """Set the uniforms a program has (the compiler drops those a variant does not read)."""
    for k, v in values.items():
        try:
            prog[k].value = v
        except KeyError:
            pass
