import numpy as np
import pytest

from toolkit.gl import renderer_string, shader_source
from toolkit.errors import InputError


def test_renderer_string_names_renderer(gl_ctx):
    s = renderer_string(gl_ctx)
    assert gl_ctx.info["GL_RENDERER"] in s
    assert gl_ctx.version_code >= 430


def test_compute_shader_runs(gl_ctx):
    src = shader_source("gl/test_add.comp")
    cs = gl_ctx.compute_shader(src)
    data = np.arange(64, dtype=np.float32)
    buf = gl_ctx.buffer(data.tobytes())
    buf.bind_to_storage_buffer(0)
    cs.run(group_x=1)
    out = np.frombuffer(buf.read(), dtype=np.float32)
    np.testing.assert_array_equal(out, data + 1.5)
    buf.release()
    cs.release()


def test_include_expands_once_and_keeps_lines():
    src = shader_source("gl/test_add.comp")
    assert src.count("float vstk_test_offset()") == 1
    assert src.startswith("#version 430\n")
    assert "#line" in src


@pytest.mark.parametrize("bad", ["../x.glsl", "gl/../../x", "nope.glsl"])
def test_bad_shader_names(bad):
    with pytest.raises(InputError):
        shader_source(bad)
