"""Buffer textures (toolkit/gl/buffer_texture.py): texelFetch sees the buffer it was last bound to."""

import numpy as np
import pytest

from toolkit.gl import buffer_texture
from toolkit.gl.buffer_texture import BufferTexture

SRC = """#version 430
layout(local_size_x = 64) in;
layout(binding = 5) uniform samplerBuffer t_f;
layout(binding = 6) uniform isamplerBuffer t_i;
layout(std430, binding = 0) writeonly buffer O { vec4 o[]; };
uniform int n;
void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i < n) o[i] = texelFetch(t_f, n - 1 - i) + vec4(float(texelFetch(t_i, i).x), 0.0, 0.0, 0.0);
}
"""


@pytest.fixture
def fetch(gl_ctx):
    if not buffer_texture.available(gl_ctx):
        pytest.skip("no GL 4.5 buffer textures in this context")
    cs = gl_ctx.compute_shader(SRC)
    tf, ti = BufferTexture(gl_ctx, "rgba32f"), BufferTexture(gl_ctx, "r32i")
    out = gl_ctx.buffer(reserve=256 * 16)

    def run(fbuf, ibuf, n):
        tf.bind(fbuf, 5)
        ti.bind(ibuf, 6)
        cs["n"] = n
        out.bind_to_storage_buffer(0)
        cs.run(-(-n // 64))
        gl_ctx.finish()
        return np.frombuffer(out.read(size=16 * n), np.float32).reshape(n, 4)

    yield run
    for o in (cs, tf, ti, out):
        o.release()


def test_texel_fetch_reads_the_bound_buffers_and_follows_rebinding(gl_ctx, fetch, rng):
    n = 200
    vals = [rng.standard_normal((n, 4)).astype(np.float32) for _ in range(2)]
    ints = [rng.integers(-1000, 1000, n).astype(np.int32) for _ in range(2)]
    fb = [gl_ctx.buffer(v.tobytes()) for v in vals]
    ib = [gl_ctx.buffer(i.tobytes()) for i in ints]
    try:
        for a, b in ((0, 0), (1, 0), (0, 1), (1, 1)):
            want = vals[a][::-1].copy()
            want[:, 0] += ints[b]
            np.testing.assert_array_equal(fetch(fb[a], ib[b], n), want)
        # a buffer written after binding: the texture views the storage, not a copy
        vals[0][:] = 7.0
        fb[0].write(vals[0].tobytes())
        got = fetch(fb[0], ib[0], n)
        np.testing.assert_array_equal(got[:, 1:], 7.0)
    finally:
        for b in fb + ib:
            b.release()


def test_unknown_format_is_refused(gl_ctx):
    with pytest.raises(ValueError, match="format 'rgb16'"):
        BufferTexture(gl_ctx, "rgb16")
