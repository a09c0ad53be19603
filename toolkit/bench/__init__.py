"""``vstk bench``: what accuracy costs in time, every method measured side by side in one run.

``runner`` times callables (warm-up, then the median of >= 5 runs, min-max), ``machine`` names the CPU and
the GL renderer, ``cases_*`` hold the workloads of each stage, ``baselines`` the classic methods the
sphere rasterizer is compared with, ``report`` writes ``bench/results.json``, ``docs/benchmarks.md`` and
the plots.
"""
