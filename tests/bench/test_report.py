import json

from toolkit.bench.plots import pareto_front, plot_error_vs_time
from toolkit.bench.report import markdown_table, render_markdown, write_run
from toolkit.bench.runner import time_it, time_round_robin


def test_pareto_front_keeps_only_undominated_points():
    times = [1.0, 2.0, 3.0, 1.5, 5.0]
    errs = [0.5, 0.2, 0.3, 0.6, 0.1]
    assert pareto_front(times, errs) == [0, 1, 4]


def test_time_it_counts_runs_and_orders_stats():
    calls = []
    t = time_it(lambda: calls.append(1), repeat=5, warmup=2)
    assert len(calls) == 7
    assert len(t.runs_ms) == 5
    assert t.min_ms <= t.median_ms <= t.max_ms


def test_round_robin_interleaves_the_methods_after_their_warmups():
    calls = []
    t = time_round_robin({"a": lambda: calls.append("a"), "b": lambda: calls.append("b")}, repeat=3,
                         warmup={"a": 2, "b": 0})
    assert calls == ["a", "a"] + ["a", "b"] * 3  # warm-ups first, then one run of each per round
    assert set(t) == {"a", "b"} and len(t["a"].runs_ms) == 3 and len(t["b"].runs_ms) == 3


def test_markdown_and_json_written(tmp_path):
    run = {
        "machine": {"cpu": "x", "cores": 2, "gl_renderer": "llvmpipe", "date_utc": "d", "commit": "c"},
        "mode": "quick",
        "elapsed_s": 1.0,
        "sections": [{"id": "s", "title": "S", "columns": ["a", "b"], "rows": [{"a": 1.23456, "b": None}],
                      "notes": ["n1"]}],
    }
    paths = write_run(run, tmp_path)
    assert json.loads(paths["results"].read_text())["sections"][0]["rows"][0]["a"] == 1.23456
    md = paths["markdown"].read_text()
    assert "| 1.235 | – |" in md and "llvmpipe" in md and "- n1" in md
    assert markdown_table(["x"], [{"x": 1e-5}]).endswith("| 1.00e-05 |")
    assert render_markdown(run).startswith("# Benchmarks")


def test_error_vs_time_plot_is_a_png(tmp_path):
    p = tmp_path / "p.png"
    plot_error_vs_time(p, "t", [{"label": "a", "family": "f", "median_ms": 1.0, "err": 0.1},
                                {"label": "b", "family": "g", "median_ms": 2.0, "err": 0.05}], "err", "error")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_only_merges_sections_into_the_previous_report(tmp_path, monkeypatch):
    from toolkit.bench import suite

    calls = []

    def fake(sid):
        def f(ctx, cfg):
            calls.append(sid)
            return {"id": sid, "title": f"{sid} {cfg.mode}", "columns": [], "rows": []}
        return f

    monkeypatch.setattr(suite, "_sections", lambda: [(s, fake(s)) for s in ("a", "b", "c")])
    suite.run_bench(suite.BenchConfig(quick=True, repo=tmp_path), progress=lambda m: None)
    run = suite.run_bench(suite.BenchConfig(quick=False, repo=tmp_path, only=("b",)), progress=lambda m: None)
    assert calls == ["a", "b", "c", "b"]
    assert [s["title"] for s in run["sections"]] == ["a quick", "b full", "c quick"]
    assert run["mode"] == "mixed"
    md = (tmp_path / "docs" / "benchmarks.md").read_text()
    assert "full mode" in md and "quick mode" in md
