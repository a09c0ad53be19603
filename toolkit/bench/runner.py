"""Timing: warm-up runs, then repeated runs; medians and min-max in milliseconds."""

from __future__ import annotations

import dataclasses
import statistics
import time
from typing import Callable


@dataclasses.dataclass
class Timing:
    """Wall-clock times of one measured callable, milliseconds."""

    runs_ms: list[float]

    @property
    def median_ms(self) -> float:
        return statistics.median(self.runs_ms)

    @property
    def min_ms(self) -> float:
        return min(self.runs_ms)

    @property
    def max_ms(self) -> float:
        return max(self.runs_ms)

    def as_dict(self) -> dict:
        return {
            "median_ms": round(self.median_ms, 4),
            "min_ms": round(self.min_ms, 4),
            "max_ms": round(self.max_ms, 4),
            "runs": len(self.runs_ms),
        }


def time_it(
    fn: Callable[[], object],
    *,
    repeat: int = 5,
    warmup: int = 1,
    sync: Callable[[], object] | None = None,
    budget_s: float | None = None,
) -> Timing:
    """Time ``fn`` after ``warmup`` calls, then ``repeat`` measured calls (the budget never cuts below 5).

    Parameters
    ----------
    sync : callable, optional
        Called after each run inside the timed region (e.g. ``ctx.finish`` so GL work is counted).
    budget_s : float, optional
        Stop repeating once this many seconds have been spent measuring (at least 5 runs are kept).
    """
    for _ in range(warmup):
        fn()
        if sync is not None:
            sync()
    runs: list[float] = []
    start_all = time.perf_counter()
    for i in range(repeat):
        t0 = time.perf_counter()
        fn()
        if sync is not None:
            sync()
        runs.append((time.perf_counter() - t0) * 1e3)
        if budget_s is not None and i >= 4 and time.perf_counter() - start_all > budget_s:
            break
    return Timing(runs)


def time_round_robin(
    fns: dict[str, Callable[[], object]],
    *,
    repeat: int = 5,
    warmup: dict[str, int] | int = 1,
    sync: Callable[[], object] | None = None,
) -> dict[str, Timing]:
    """Time several callables in rounds: after their warm-up calls, each round runs every callable once,
    in order, ``repeat`` rounds. On a machine whose load changes over tens of seconds (a shared VM),
    a slow phase then hits every method alike instead of the few that ran during it, so the medians
    compare methods fairly. ``warmup``: calls per key (a dict) or for all; ``sync`` as in :func:`time_it`.
    """
    for key, fn in fns.items():
        for _ in range(warmup.get(key, 1) if isinstance(warmup, dict) else warmup):
            fn()
            if sync is not None:
                sync()
    runs: dict[str, list[float]] = {key: [] for key in fns}
    for _ in range(repeat):
        for key, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            if sync is not None:
                sync()
            runs[key].append((time.perf_counter() - t0) * 1e3)
    return {key: Timing(r) for key, r in runs.items()}
