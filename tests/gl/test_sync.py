"""glFinish without the GIL: the GL work is done on return, and another Python thread runs meanwhile
(llvmpipe runs a draw's fragments when it is flushed, so the wait is the draw's work)."""

import threading
import time

import numpy as np
import pytest

_VERT = """#version 430
void main() { vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
              gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0); }"""
_FRAG = """#version 430
out vec4 o;
void main() { float x = gl_FragCoord.x; for (int k = 0; k < 400; k++) x = sin(x) + 1.0; o = vec4(x, 1.0, 0.0, 1.0); }"""


def _wait_and_ticks(ctx, wait):
    import moderngl

    prog = ctx.program(vertex_shader=_VERT, fragment_shader=_FRAG)
    tex = ctx.texture((512, 512), 4, dtype="f4")
    fbo = ctx.framebuffer([tex])
    vao = ctx.vertex_array(prog, [])
    ticks, stop = [], threading.Event()

    def other():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    th = threading.Thread(target=other)
    th.start()
    time.sleep(0.02)
    with ctx.scope(fbo):
        fbo.viewport = (0, 0, 512, 512)
        vao.render(moderngl.TRIANGLES, vertices=3)
        t0 = time.perf_counter()
        wait()
        t1 = time.perf_counter()
    stop.set()
    th.join()
    out = np.frombuffer(tex.read(), np.float32).reshape(512, 512, 4)
    for o in (vao, fbo, tex, prog):
        o.release()
    return t1 - t0, sum(t0 < t < t1 for t in ticks), out


@pytest.mark.gl
def test_finish_completes_the_work_and_releases_the_gil(gl_ctx):
    from toolkit.gl.sync import _gl_finish, finish

    if _gl_finish() is None:
        pytest.skip("no glFinish entry point through EGL")
    dt, ticks, out = _wait_and_ticks(gl_ctx, lambda: finish(gl_ctx))
    assert np.all(out[..., 1] == 1.0) and np.isfinite(out).all()  # every fragment written on return
    dt_m, ticks_m, _ = _wait_and_ticks(gl_ctx, gl_ctx.finish)
    # moderngl keeps the GIL: the other thread stands still (a tick may fall between reading t0 and the
    # call taking the GIL, and one between its return and t1: at most 2, where a released GIL gives
    # one a millisecond; seen: 2 ticks in a 187 ms wait on a loaded machine)
    assert ticks_m <= 2, (dt_m, ticks_m)
    if dt > 0.03:  # a wait long enough to see
        assert ticks >= 3, (dt, ticks)
