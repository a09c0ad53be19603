"""Which passes run, which are cached, which are skipped and why -- and counters that prove it.

``COUNTERS`` counts every computation of an optional effect (``lens_distortion``, ``npp``,
``mirror``, ``incidence``, ``inverse_square``, ``vignetting``, ``blend``) and of each bake
(``bake:<projector>``); tests reset it and assert that undeclared effects are never computed.
"""

from __future__ import annotations

from collections import Counter

COUNTERS: Counter = Counter()


def reset_counters() -> None:
    """Zero :data:`COUNTERS` (tests call this first)."""
    COUNTERS.clear()
