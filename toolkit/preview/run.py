"""One preview run (what ``vstk preview`` does): compute, print the table, write the PNG / JSON / HTML."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def contribution(venue, active, effect, *, prev_with, build) -> np.ndarray:
    """``(H, W, 3)``: the audience's view (compensation off) with ``effect`` minus without it, in the
    display units of ``prev_with`` (its fitted scale)."""
    other = sorted(active - {effect}) if effect in active else sorted(active | {effect})
    prev_other = build(",".join(other) if other else "none")
    k = prev_with.audience["errors"]["compensated"]["scale"] or 1.0
    on, off = (prev_with, prev_other) if effect in active else (prev_other, prev_with)
    return (on.audience["lux_raw"] - off.audience["lux_raw"]) * k


def run_preview(venue, *, output, eye=None, content=None, effects=None, diff=None, scale=0.25, bake_dir=None,
                contrast=None, html=None, interactive=False, log=print, png=True, keep=None, **build_kw) -> dict:
    """Build the preview, print its plan-independent figures, write the outputs; ``build_kw`` go to
    :func:`toolkit.preview.pipeline.build_preview` (``view_size``, ``surface_vertices``, ``ctx``, ...).
    ``keep`` holds state between calls of one ``--watch``: the PNG's 3D scene (see
    :func:`toolkit.preview.report.write_png`) and the build's (``build_preview(keep=)``).
    The result's ``timings_s`` has the seconds of the outputs (``png_s``, ``json_s``, ``html_s``)."""
    import time
    from toolkit.preview.pipeline import build_preview
    from toolkit.preview.report import print_table, write_png, write_summary

    def build(spec, kept=None):
        return build_preview(venue, eye=eye, content=content, effects=spec, scale=scale, bake_dir=bake_dir,
                             contrast=contrast, log=log, keep=kept, **build_kw)

    prev = build(effects, keep)
    for w in prev.warnings:
        log(f"warning: {w}")
    print_table(prev, echo=log)
    d = None
    if diff is not None:
        d = (diff, contribution(venue, prev.active, diff, prev_with=prev, build=build))
    out = {"timings_s": {}}
    if png:
        t = time.perf_counter()
        out["png"] = str(write_png(prev, output, diff=d, log=log, keep=keep))
        out["timings_s"]["png_s"] = time.perf_counter() - t
        t = time.perf_counter()
        out["json"] = str(write_summary(prev, Path(output).with_suffix(".json")))
        out["timings_s"]["json_s"] = time.perf_counter() - t
        log(f"preview: wrote {out['png']} and {out['json']}")
    if html is not None:
        from toolkit.preview.html import write_html

        t = time.perf_counter()
        out["html"] = str(write_html(prev, html))
        out["timings_s"]["html_s"] = time.perf_counter() - t
        log(f"preview: wrote {out['html']}")
    if interactive:
        from toolkit.preview.interactive import show

        def rebuild(new_eye):
            return build_preview(venue, eye=new_eye, content=content, effects=effects, scale=scale,
                                 bake_dir=bake_dir, contrast=contrast, log=log, **build_kw)

        show(prev, rebuild=rebuild)
    out["preview"] = prev
    return out
