"""Benchmark plots (matplotlib, Agg): error vs time with the Pareto front, and log-log scaling."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from toolkit.io.atomic import atomic_path


def pareto_front(times: list[float], errors: list[float]) -> list[int]:
    """Indices of the points no other point beats in both time and error (lower is better), by time."""
    order = sorted(range(len(times)), key=lambda i: (times[i], errors[i]))
    front, best = [], float("inf")
    for i in order:
        if errors[i] < best:
            front.append(i)
            best = errors[i]
    return front


def _save(fig, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")


def plot_error_vs_time(path: Path, title: str, points: list[dict], error_key: str, error_label: str) -> None:
    """One point per method x setting: ``{"label", "family", "median_ms", error_key}``; Pareto front marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = [p for p in points if p.get(error_key) is not None and p.get("median_ms")]
    fig, ax = plt.subplots(figsize=(7.5, 5))
    families = sorted({p["family"] for p in pts})
    markers = "osD^v<>px*"
    for j, fam in enumerate(families):
        sel = [p for p in pts if p["family"] == fam]
        ax.scatter([p["median_ms"] for p in sel], [max(p[error_key], 1e-6) for p in sel],
                   marker=markers[j % len(markers)], s=40, label=fam)
        for p in sel:
            ax.annotate(p["label"], (p["median_ms"], max(p[error_key], 1e-6)), fontsize=6,
                        xytext=(3, 3), textcoords="offset points")
    if pts:
        idx = pareto_front([p["median_ms"] for p in pts], [p[error_key] for p in pts])
        fx = [pts[i]["median_ms"] for i in idx]
        fy = [max(pts[i][error_key], 1e-6) for i in idx]
        ax.step(fx, fy, where="post", color="k", lw=1, ls="--", label="Pareto front")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("ms per frame (median)")
    ax.set_ylabel(error_label)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    _save(fig, path)
    plt.close(fig)


def plot_scaling(path: Path, title: str, series: dict[str, tuple[list[float], list[float]]], xlabel: str) -> None:
    """Log-log time vs size, one line per method: ``{method: (xs, ms)}``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, (xs, ys) in series.items():
        xs = np.asarray(xs, dtype=float)
        ys = np.asarray(ys, dtype=float)
        ok = np.isfinite(ys) & (ys > 0)
        ax.plot(xs[ok], ys[ok], marker="o", label=name)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("ms per frame (median)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    _save(fig, path)
    plt.close(fig)
