"""Venue errors: one line ``FILE:LINE:COL: key.path: what is wrong (allowed: ...)``.

Key paths are written the way a reader finds them in the file: mapping keys joined by dots and
list items in brackets, e.g. ``projectors[0].pose.up``. Lines and columns are 1-based.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence

from toolkit.errors import InputError

KeyPath = tuple  # tuple of str (mapping keys) and int (list indices)


def format_path(path: Sequence[str | int]) -> str:
    """Write a key path as ``a.b[0].c``; the empty path is ``(document)``.

    >>> format_path(("projectors", 0, "pose", "up"))
    'projectors[0].pose.up'
    """
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            part = str(part)
            out += ("." if out else "") + (part if len(part) <= 40 else part[:37] + "...")
    return out or "(document)"


def closest(word: str, choices: Iterable[str]) -> str | None:
    """The choice closest to ``word`` (difflib ratio >= 0.6), or None."""
    choices = [str(c) for c in choices]
    match = difflib.get_close_matches(str(word), choices, n=1, cutoff=0.6)
    if match:
        return match[0]
    # a prefix is a good hint too ("radius" for "radius_m")
    prefixed = [c for c in choices if c.startswith(str(word)) or str(word).startswith(c)]
    return prefixed[0] if len(prefixed) == 1 else None


class VenueError(InputError):
    """A bad venue file; ``str()`` is ``FILE:LINE:COL: key.path: message (allowed: ...)``.

    Attributes ``file``, ``line``, ``col`` (1-based, or None when unknown), ``path`` (a key path
    tuple), ``reason`` (the message alone) and ``allowed`` (a string or None) are kept for tools.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        line: int | None = None,
        col: int | None = None,
        path: Sequence[str | int] = (),
        allowed: str | Sequence[str] | None = None,
    ):
        if allowed is not None and not isinstance(allowed, str):
            allowed = ", ".join(str(a) for a in allowed)
        self.file = file
        self.line = line
        self.col = col
        self.path = tuple(path)
        self.reason = " ".join(str(message).split())
        self.allowed = allowed
        where = f"{file or '<venue>'}:{line or 1}:{col or 1}"
        text = f"{where}: {format_path(self.path)}: {self.reason}"
        if allowed:
            text += f" (allowed: {allowed})"
        super().__init__(text)
