"""Shader sources from the installed ``toolkit.shaders`` package, with ``#include "file.glsl"``.

GLSL is shared through includes, never string replacement: ``#include "projection/universal.glsl"``
is resolved relative to the shaders root, each file at most once per program (include guards are
implicit), and ``#line`` directives keep compiler messages pointing at the right file and line.
"""

from __future__ import annotations

import functools
import re
import weakref
from importlib import resources

from toolkit.errors import InputError

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
_GLSL_VERSION = "#version 430"


def _root():
    return resources.files("toolkit.shaders")


@functools.lru_cache(maxsize=None)
def _read(name: str) -> str:
    node = _root()
    for part in name.split("/"):
        if part in ("", ".", ".."):
            raise InputError(f"shader name {name!r}: path parts '', '.', '..' are not allowed")
        node = node / part
    if not node.is_file():
        raise InputError(f"shader {name!r} not found in toolkit.shaders")
    return node.read_text(encoding="utf-8")


def shader_source(name: str, defines: dict[str, object] | None = None) -> str:
    """Return the complete source of shader ``name`` with includes expanded.

    Parameters
    ----------
    name : str
        Path relative to the shaders root, e.g. ``"maps/viewer_map.comp"``.
    defines : dict, optional
        ``#define KEY VALUE`` lines inserted right after the ``#version`` line.
    """
    seen: set[str] = set()
    file_ids: dict[str, int] = {}
    out: list[str] = []

    def expand(fname: str) -> None:
        if fname in seen:
            return
        seen.add(fname)
        fid = file_ids.setdefault(fname, len(file_ids))
        out.append(f"#line 1 {fid}")
        for lineno, line in enumerate(_read(fname).splitlines(), start=1):
            m = _INCLUDE.match(line)
            if m:
                expand(m.group(1))
                out.append(f"#line {lineno + 1} {fid}")
            elif line.strip().startswith("#version"):
                out.append("")  # the version line is emitted once, at the top
            else:
                out.append(line)

    expand(name)
    header = [_GLSL_VERSION]
    for key, value in (defines or {}).items():
        header.append(f"#define {key} {value}")
    return "\n".join(header + out) + "\n"


def load_shader(ctx, name: str, defines: dict[str, object] | None = None):
    """Compile the compute shader ``name`` (``*.comp``) in ``ctx`` and return it."""
    return ctx.compute_shader(shader_source(name, defines))


_CONTEXT_PROGRAMS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def context_programs(ctx) -> dict:
    """A dict of compiled programs kept with ``ctx`` while it lives (the rasterizers' and their
    triangle setups' compute programs, by name and defines): a rasterizer made for a new map (every
    --watch save, each ``vstk render``) compiles nothing again (~50 ms a rasterizer on llvmpipe, even
    from Mesa's shader cache). Sharing a program is safe where every dispatch sets the uniforms it
    reads right before it runs. A released context's programs are never handed out: a new context is
    another key."""
    try:
        return _CONTEXT_PROGRAMS.setdefault(ctx, {})
    except TypeError:  # not weak-referenceable (a stand-in context): a dict of its own
        return {}


def set_uniform(prog, name: str, value) -> None:
    """``prog[name] = value``, or nothing where the compiler optimized the uniform out (a define
    that made it unused)."""
    try:
        prog[name] = value
    except KeyError:
        pass
