"""GPU perspective maps: the GLSL twins in ``shaders/projection/`` run as one compute shader.

The GL context is passed in (``toolkit.gl.create_context``). Each model packs its parameters into
16 floats (``vec4 u_p[4]``) read by its ``vstk_<name>_unproject`` GLSL function; the layout of every
model is written next to its GLSL function. Maps are computed in row chunks, so 4096x4096 needs no
more than ``CHUNK_PIXELS * 13`` bytes of GPU buffer at a time (xyz float32 + one validity byte).

Big maps (:data:`SPECIALIZE_PIXELS`) run a program compiled for the model and its 16 parameters as
constants: the compiler then drops the other models and the branches the parameters decide, which
matters on llvmpipe (it executes every branch of a uniform switch under a mask): 4096x4096 in about
0.3-0.6 s instead of 2.5-3 s of dispatch there. The parameters are written as exact float32 bit
patterns (``uintBitsToFloat``): the constants are the uniforms' values (the compiler may still fold
and reorder float32 arithmetic; the parity tests check both paths against numpy).
"""

from __future__ import annotations

import numpy as np

from toolkit.projection.base import _size, aov_scale, small_pages
from toolkit.projection.spec import parse_model

__all__ = ["gl_perspective_map", "gl_project", "gl_params", "MODEL_IDS", "CHUNK_PIXELS"]

MODEL_IDS = {"universal": 1, "rectilinear": 1, "stereographic": 1, "fisheye": 1, "equisolid": 1,
             "orthographic": 1, "panorama": 2, "dome": 3, "equirect": 4, "cubemap": 5, "nscreen": 6, "vr": 7,
             "spherelens": 8, "ellipsoid": 9, "oblique": 10, "offaxis": 11,
             "pinhole_camera": 12, "fisheye_camera": 14}  # pinhole_camera with a seed distortion: 13

#: pixels per dispatch (12 bytes of direction + 1 validity byte each in the SSBOs)
CHUNK_PIXELS = 1 << 22
_LOCAL = (16, 8)


def _hi_lo(x):
    x = np.asarray(x, dtype=np.float64)
    hi = x.astype(np.float32).astype(np.float64)
    return hi, x - hi


def gl_params(model, size, op="unproject"):
    """``(model_id, (4, 4) float32)``: the uniforms ``u_model`` and ``u_p`` of ``map.comp`` (``op="unproject"``)
    or ``project.comp`` (``op="project"``; the same except for ``oblique`` and ``offaxis``)."""
    model = parse_model(model)
    p = np.zeros((4, 4), dtype=np.float64)
    name = model.name
    w, h = _size(size)
    if name not in MODEL_IDS:
        raise NotImplementedError(f"no GLSL twin for model {name!r}")
    if name == "pinhole_camera":
        from toolkit.projection.distortion import SeedDistortion
        from toolkit.projection.gl_lens import lens_uniforms

        fx, fy, cx, cy = model.intrinsics(size)
        p[0] = [fx / w, fy / h, (cx + 0.5) / w, (cy + 0.5) / h]
        if model.distortion is not None:
            _, c = lens_uniforms(model.distortion)
            p[1:] = c
        mid = 13 if isinstance(model.distortion, SeedDistortion) else 12
        return mid, p.astype(np.float32)
    if name == "fisheye_camera":
        lens = model._lens_for(size)
        p[0] = [lens.fx / w, lens.fy / h, (lens.cx + 0.5) / w, (lens.cy + 0.5) / h]
        p[1] = lens.k
        p[2, :2] = [lens.theta_max, lens.theta_d_max]
        return MODEL_IDS[name], p.astype(np.float32)
    if MODEL_IDS[name] == 1:
        p[0] = [*aov_scale(model.fov_type(), size), model.k, model.h]
        ck = np.tan(model.k * model.h) if model.k > 0 else np.sin(model.k * model.h)
        p[1] = [model.l, model.m, model.t0, ck]
        if model.k < 0:
            # asin argument squared = A u^2 + B w^2 with u, w = 2 st - 1: A, B as float hi + lo, because
            # near the image circle asin amplifies their float32 rounding past the budget
            sx, sy = aov_scale(model.fov_type(), size)
            for j, val in enumerate(((ck * sx) ** 2, model.l * (ck * sy) ** 2)):
                hi_ = np.float64(np.float32(val))
                p[2, 2 * j:2 * j + 2] = [hi_, val - hi_]
    elif name == "panorama":
        p[0] = [model.omega, model._h(size), 0, 0]
    elif name == "dome":
        p[0] = [*aov_scale(model.fov_type(), size), model.theta_max, model.o]
        p[1] = [model.ca, model.sa, 0, 0]
    elif name == "equirect":
        p[0] = [model.hf, model.vf, 0, 0]
    elif name == "cubemap":
        idx = ["rludfb".index(c) for c in model.params["order"]]
        p[0] = idx[:4]
        p[1, :2] = idx[4:]
        slot = [model.params["order"].index(c) for c in "rludfb"]
        p[2] = slot[:4]
        p[3, :2] = slot[4:]
    elif name == "nscreen":
        p[0] = [model.n, model.omega, model.tan_h, w / (model.n * h)]
    elif name == "vr":
        p[0] = [model.cot, model.params["ipd"], model.k1, model.k2]
        p[1] = [model.norm, min(model.r_max, 1e30), 2.0 * w / h, 1.0 if model.params["eye"] == "right" else 0.0]
        p[2, 0] = min(model.rd_max, 1e30)
        # f'x = s S - C (S = 2 W / H, C = lens centre * S) as float hi + lo: with a wide fov (cot -> 0)
        # the direction near the lens centre amplifies their rounding by 1 / cot
        big_s = 2.0 * w / h
        ipd = model.params["ipd"]
        (p[2, 1], p[2, 2]) = _hi_lo(big_s)
        (p[2, 3], p[3, 0]) = _hi_lo((0.5 - 0.5 * ipd) * big_s)
        (p[3, 1], p[3, 2]) = _hi_lo((0.5 + 0.5 * ipd) * big_s)
    elif name == "spherelens":
        p[0] = [*aov_scale(model.fov_type(), size), model.c, 0]
        p[2] = _rim_terms(aov_scale(model.fov_type(), size), model.c)
    elif name == "ellipsoid":
        p[0] = [*aov_scale(model.fov_type(), size), model.c, model.c_over_a]
        p[1, :3] = [model.b_over_a, model.a, model.b]
        p[2] = _rim_terms(aov_scale(model.fov_type(), size), model.c)
    elif name == "oblique" and op == "unproject":
        # P / d = k + (2s-1) A + (2t-1) B, A = sx tan(fov/2) l, B = sy tan(fov/2) m, as float hi + lo:
        # a plane passing near the eye makes |P| small and amplifies their rounding
        sx, sy = aov_scale(model.fov_type(), size)
        t = model.ext / model.d
        p[0, :3], p[1, :3] = _hi_lo(sx * t * model.l_)
        p[2, :3], p[3, :3] = _hi_lo(sy * t * model.m_)
    elif name == "oblique":
        p[0] = [*aov_scale(model.fov_type(), size), model.d, model.ext]
        p[1, :3] = model.l_
        p[2, :3] = model.m_
        p[3, :3] = model.n_
    elif name == "offaxis" and op == "unproject":
        p[0, :3], p[1, :3], p[2, :3], p[3, :3] = model.tl, model.u, model.v, model.eye
    elif name == "offaxis":
        # s = s0 + lam (a.v), t = t0 + lam (b.v), lam = dist / (n.v): the dual basis (a, b) of (u, v)
        # in the screen plane, computed here in float64 (a skewed wall makes the 2x2 solve ill-conditioned)
        a = model.gram_inv[0, 0] * model.u + model.gram_inv[0, 1] * model.v
        b = model.gram_inv[1, 0] * model.u + model.gram_inv[1, 1] * model.v
        q0 = model.eye - model.tl
        p[0, :3], p[0, 3] = a, a @ q0
        p[1, :3], p[1, 3] = b, b @ q0
        p[2, :3], p[2, 3] = model.normal, model.dist
    return MODEL_IDS[name], p.astype(np.float32)


def _rim_terms(scale, c):
    """``(A hi, A lo, B hi, B lo)`` with ``|u|^2 = A (2s-1)^2 + B (2t-1)^2``: near the rim of a hemispherical
    lens ``sqrt(1 - |u|^2)`` amplifies the float32 rounding of ``scale * c``, so the shader gets them
    as float hi + lo pairs and works in double."""
    out = []
    for val in ((scale[0] * c) ** 2, (scale[1] * c) ** 2):
        hi = np.float64(np.float32(val))
        out += [hi, val - hi]
    return out


_PROGRAMS: "dict[tuple, object]" = {}
#: specialized map programs kept per context (least recently used dropped first)
SPECIALIZED_CACHE = 32
#: maps of at least this many pixels get a program specialized to the model and its parameters
#: (compiled once per parameter set, ~0.1 s on llvmpipe; 2-3x faster there), smaller ones use the
#: generic program (one for every model, parameters as uniforms)
SPECIALIZE_PIXELS = 1 << 18


def _program(ctx, name="projection/map.comp", defines=None):
    from toolkit.gl import load_shader

    key = (id(ctx), name, tuple(sorted((defines or {}).items())))
    prog = _PROGRAMS.pop(key, None)
    if prog is None or getattr(prog, "ctx", ctx) is not ctx:
        if any(k[0] != id(ctx) for k in _PROGRAMS):
            _PROGRAMS.clear()  # one context at a time; never keep a released one
        prog = load_shader(ctx, name, defines)
        if defines:
            special = [k for k in _PROGRAMS if k[2]]
            for k in special[:max(0, len(special) - SPECIALIZED_CACHE + 1)]:
                _PROGRAMS.pop(k).release()
    _PROGRAMS[key] = prog  # (re)inserted last: the dict order is the use order
    return prog


def _float_literal(x) -> str:
    """A GLSL constant expression with exactly the bits of float32 ``x``."""
    return f"uintBitsToFloat({int(np.float32(x).view(np.uint32))}u)"


def _specialized_defines(model_id, params) -> dict:
    rows = ", ".join("vec4(" + ", ".join(_float_literal(v) for v in row) + ")" for row in params)
    return {"VSTK_MODEL": int(model_id), "VSTK_PARAMS": f"vec4[4]({rows})"}


def gl_perspective_map(ctx, model_or_spec, size):
    """The float32 perspective map of a model, computed by the GLSL twins.

    Parameters
    ----------
    ctx : moderngl.Context
        An OpenGL 4.3+ context (passed in; see :func:`toolkit.gl.create_context`).
    model_or_spec : PerspectiveModel or str
    size : (int, int)
        ``(width, height)``.

    Returns
    -------
    dirs : (H, W, 3) float32
        Unit directions, 0 where invalid.
    valid : (H, W) bool

    Notes
    -----
    The shader writes the directions as packed float triples and the validity as one byte per pixel,
    and both are read straight into the returned arrays (no conversion pass on the CPU). Maps of at
    least :data:`SPECIALIZE_PIXELS` pixels use a program compiled for the model and its parameters.
    """
    w, h = _size(size)
    model_id, params = gl_params(model_or_spec, size)
    if w * h >= SPECIALIZE_PIXELS:
        prog = _program(ctx, "projection/map.comp", _specialized_defines(model_id, params))
    else:
        prog = _program(ctx, "projection/map.comp")
        prog["u_model"].value = model_id
        prog["u_p"].write(params.tobytes())
    prog["u_size"].value = (w, h)
    quads = (w + 3) // 4
    rows = max(1, min(h, CHUNK_PIXELS // w))
    with small_pages():  # the arrays are filled once, by the downloads
        dirs = np.empty((h, w, 3), dtype=np.float32)
        vbytes = np.empty((h, 4 * quads), dtype=np.uint8)
    dview = memoryview(dirs.reshape(-1)).cast("B")
    vview = memoryview(vbytes.reshape(-1))
    dbuf = ctx.buffer(reserve=rows * w * 12)
    vbuf = ctx.buffer(reserve=rows * quads * 4)
    try:
        dbuf.bind_to_storage_buffer(0)
        vbuf.bind_to_storage_buffer(1)
        for r0 in range(0, h, rows):
            n = min(rows, h - r0)
            prog["u_row0"].value = r0
            prog["u_rows"].value = n
            prog.run(group_x=(quads + _LOCAL[0] - 1) // _LOCAL[0], group_y=(n + _LOCAL[1] - 1) // _LOCAL[1])
            dbuf.read_into(dview, size=n * w * 12, write_offset=r0 * w * 12)
            vbuf.read_into(vview, size=n * quads * 4, write_offset=r0 * quads * 4)
    finally:
        dbuf.release()
        vbuf.release()
    valid = vbytes.view(np.bool_)  # the shader writes bytes 0 / 1
    if 4 * quads != w:
        valid = np.ascontiguousarray(valid[:, :w])
    return dirs, valid


def gl_project(ctx, model_or_spec, dirs, size):
    """Directions to picture coordinates with the GLSL twins (``vstk_project``), float32.

    Parameters
    ----------
    ctx : moderngl.Context
    model_or_spec : PerspectiveModel or str
    dirs : (..., 3) float
        Directions in the model's frame (any length).
    size : (int, int)
        ``(width, height)``.

    Returns
    -------
    st : (..., 2) float32
        0 where invalid.
    valid : (...,) bool
    """
    v = np.asarray(dirs, dtype=np.float32)
    shape = v.shape[:-1]
    flat = np.zeros((int(np.prod(shape, dtype=np.int64)), 4), dtype=np.float32)
    flat[:, :3] = np.where(np.isfinite(v), v, 0.0).reshape(-1, 3)
    model_id, params = gl_params(model_or_spec, size, op="project")
    prog = _program(ctx, "projection/project.comp")
    prog["u_model"].value = model_id
    prog["u_p"].write(params.tobytes())
    out = np.empty((flat.shape[0], 4), dtype=np.float32)
    step = CHUNK_PIXELS
    for i0 in range(0, flat.shape[0], step):
        part = flat[i0:i0 + step]
        src = ctx.buffer(part.tobytes())
        dst = ctx.buffer(reserve=part.nbytes)
        try:
            src.bind_to_storage_buffer(0)
            dst.bind_to_storage_buffer(1)
            prog["u_count"].value = part.shape[0]
            prog.run(group_x=(part.shape[0] + 63) // 64)
            out[i0:i0 + part.shape[0]] = np.frombuffer(dst.read(), dtype=np.float32).reshape(-1, 4)
        finally:
            src.release()
            dst.release()
    valid = (out[:, 2] > 0.5) & np.all(np.isfinite(v.reshape(-1, 3)), axis=-1)
    st = np.where(valid[:, None], out[:, :2], np.float32(0))
    return st.reshape(shape + (2,)), valid.reshape(shape)
