"""OpenGL plumbing: a standalone EGL context and shader loading with ``#include``.

Contexts are created by the caller and passed in explicitly; nothing here holds a global context.
"""

from toolkit.gl.context import create_context, gl_context, renderer_string
from toolkit.gl.shaders import load_shader, shader_source

__all__ = ["create_context", "gl_context", "renderer_string", "load_shader", "shader_source"]
