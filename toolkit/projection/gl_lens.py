"""GPU twins of the lens models: OpenCV / seed distortion and Kannala–Brandt (``shaders/projection``).

``gl_lens_eval(ctx, op, lens, points) -> (out, valid)`` runs ``projection/lens_eval.comp``: ``op`` is
``distort`` | ``undistort`` (``lens`` an :class:`OpenCVDistortion` or :class:`SeedDistortion`, points
``(..., 2)``) or ``kb_project`` (points ``(..., 3)``) | ``kb_unproject`` (points ``(..., 2)`` pixels)
with a :class:`KannalaBrandt`. float32; the GLSL undistort runs 12 Newton steps and is valid to
1e-5 (relative residual), the float64 numpy one is the reference.
"""

from __future__ import annotations

import numpy as np

from toolkit.projection.distortion import OpenCVDistortion, SeedDistortion
from toolkit.projection.kannala_brandt import KannalaBrandt

__all__ = ["gl_lens_eval", "lens_uniforms"]

_OPS = {"distort": 0, "undistort": 1, "kb_project": 2, "kb_unproject": 3}


def lens_uniforms(lens) -> tuple[int, np.ndarray]:
    """``(u_model, (3, 4) float32 u_c)`` for a distortion or Kannala–Brandt lens."""
    c = np.zeros((3, 4))
    if isinstance(lens, OpenCVDistortion):
        c[0] = lens.k[:4]
        c[1] = [lens.k[4], lens.k[5], lens.p[0], lens.p[1]]
        c[2] = lens.s
        return 0, c.astype(np.float32)
    if isinstance(lens, SeedDistortion):
        if lens.k.size > 4:
            raise ValueError(f"the GLSL seed distortion takes at most 4 radial coefficients, got {lens.k.size}")
        c[0, : lens.k.size] = lens.k
        c[1] = [lens.p[0], lens.p[1], lens.q[0], lens.q[1]]
        return 1, c.astype(np.float32)
    if isinstance(lens, KannalaBrandt):
        c[0] = [lens.fx, lens.fy, lens.cx, lens.cy]
        c[1] = lens.k
        c[2, :2] = [lens.theta_max, lens.theta_d_max]
        return 0, c.astype(np.float32)
    raise TypeError(f"no GLSL twin for {type(lens).__name__}")


def gl_lens_eval(ctx, op: str, lens, points):
    """Evaluate a lens function on the GPU; see the module docstring. Returns ``(out float32, valid)``."""
    from toolkit.projection.gl import _program

    if op not in _OPS:
        raise ValueError(f"op={op!r}: allowed {', '.join(_OPS)}")
    pts = np.asarray(points, dtype=np.float32)
    nin = 3 if op == "kb_project" else 2
    if pts.shape[-1:] != (nin,):
        raise ValueError(f"{op}: points must have shape (..., {nin}), got {pts.shape}")
    shape = pts.shape[:-1]
    flat = np.zeros((int(np.prod(shape, dtype=np.int64)), 4), dtype=np.float32)
    flat[:, :nin] = np.where(np.isfinite(pts), pts, 0.0).reshape(-1, nin)
    model, c = lens_uniforms(lens)
    prog = _program(ctx, "projection/lens_eval.comp")
    prog["u_op"].value = _OPS[op]
    prog["u_model"].value = model
    prog["u_c"].write(c.tobytes())
    prog["u_count"].value = flat.shape[0]
    src = ctx.buffer(flat.tobytes())
    dst = ctx.buffer(reserve=flat.nbytes)
    try:
        src.bind_to_storage_buffer(0)
        dst.bind_to_storage_buffer(1)
        prog.run(group_x=max(1, (flat.shape[0] + 63) // 64))
        out = np.frombuffer(dst.read(), dtype=np.float32).reshape(-1, 4).copy()
    finally:
        src.release()
        dst.release()
    nout = 3 if op == "kb_unproject" else 2
    valid = (out[:, nout] > 0.5) & np.all(np.isfinite(pts.reshape(-1, nin)), axis=-1)
    res = np.where(valid[:, None], out[:, :nout], np.float32(0))
    return res.reshape(shape + (nout,)), valid.reshape(shape)
