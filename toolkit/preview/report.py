"""The preview's outputs: the PNG of several views, the figures as JSON, the table on the console."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from toolkit.io.atomic import atomic_path, atomic_write_text

GAMMA = 2.2


def _fmt(x, nd=1):
    return "-" if x is None else (f"{x:.{nd}f}" if isinstance(x, float) else str(x))


def table_rows(table) -> list[list[str]]:
    """Rows of the figures table (header first), projectors then the venue."""
    head = ["", "px/deg med (min-max)", "at 60 px/deg", "px/m med (min-max)", "stretch med/p95",
            "incidence med/max", "overlap", "illuminance min-max", "uniformity before->after"]
    rows = [head]
    for r in table["projectors"] + [table["venue"]]:
        pd, pm, st, inc = r["px_per_deg"], r["px_per_m"], r["stretch"], r["incidence_deg"]
        lux = r.get("illuminance_lux") or r.get("illuminance_rel")
        unit = " lx" if "illuminance_lux" in r else " (rel)"
        if r["projector"] == "venue":
            ov = ", ".join(f"{k}x:{v}" for k, v in r["overlap_count"].items())
            acu = "-"
        else:
            ov = _fmt(r["overlap_pct"]) + "%" if r["overlap_pct"] is not None else "-"
            acu = _fmt(r["pct_at_acuity"]) + "%" if r["pct_at_acuity"] is not None else "-"
        rows.append([
            r["projector"], f"{_fmt(pd['median'])} ({_fmt(pd['min'])}-{_fmt(pd['max'])})", acu,
            f"{_fmt(pm['median'], 0)} ({_fmt(pm['min'], 0)}-{_fmt(pm['max'], 0)})",
            f"{_fmt(st['median'], 2)}/{_fmt(st['p95'], 2)}", f"{_fmt(inc['median'])}/{_fmt(inc['max'])} deg", ov,
            f"{_fmt(lux['min'], 0 if unit == ' lx' else 3)}-{_fmt(lux['max'], 0 if unit == ' lx' else 3)}{unit}",
            f"{_fmt(r['uniformity_before'], 3)} -> {_fmt(r['uniformity_after'], 3)}",
        ])
    return rows


def print_table(prev, echo=print) -> None:
    from rich.console import Console
    from rich.table import Table

    rows = table_rows(prev.table)
    t = Table(title=f"quality of {prev.venue.name!r} from the viewer at "
                    f"{', '.join(f'{x:g}' for x in prev.eye)} (effects: {', '.join(sorted(prev.active)) or 'none'})")
    for h in rows[0]:
        t.add_column(h or "projector")
    for r in rows[1:]:
        t.add_row(*r)
    Console(width=200).print(t)
    e = prev.audience["errors"]
    echo(f"audience view vs intent: compensated mean |error| {_fmt(e['compensated']['mean_abs'], 4)} "
         f"(PSNR {_fmt(e['compensated']['psnr_db'])} dB), uncompensated {_fmt(e['uncompensated']['mean_abs'], 4)} "
         f"(PSNR {_fmt(e['uncompensated']['psnr_db'])} dB) over {e['compensated']['pixels']} pixels")


def summary(prev, extra: dict | None = None) -> dict:
    """JSON-ready figures of a preview."""
    return {
        "venue": prev.venue.name, "source": str(prev.venue.source_path), "eye": prev.eye.tolist(),
        "effects": sorted(prev.active), "scale": prev.scale, "gl_renderer": prev.gl_renderer,
        "audience_vs_intent": prev.audience["errors"], "audience_view": prev.audience["model"],
        "quality": prev.table, "warnings": prev.warnings,
        "timings_s": {k: round(v, 3) for k, v in prev.timings_s.items()}, **(extra or {}),
    }


def _err_img(err):
    import matplotlib

    e = np.clip(np.max(err, axis=-1) / 0.25, 0, 1)
    return matplotlib.colormaps["inferno"](e)[..., :3]


def write_png(prev, path, *, diff=None, window=(560, 420), log=lambda s: None, keep=None) -> Path:
    """The preview PNG: 3D views, the audience's view against the intent, error maps, quality maps, table.

    ``diff``: optional ``(effect, map (H, W, 3))``: what one effect contributes to the audience's view.
    ``keep``: optional dict that holds the 3D scene between calls (``--watch``): the next call updates
    its arrays (:meth:`toolkit.preview.scene3d.Scene3D.update`) instead of building it again, renders
    without multisampling and writes the PNG with zlib level 1 (speed over size while watching).
    """
    import matplotlib

    from toolkit.preview import scene3d

    a = prev.audience
    e = a["errors"]
    panels = []
    sc = keep.get("scene") if keep is not None else None
    if sc is None or tuple(keep.get("window", ())) != tuple(window) or not sc.update(prev):
        log("preview: building the 3D scene")
        sc = scene3d.Scene3D(prev, window_size=window, multi_samples=0 if keep is not None else None)
        if keep is not None:
            keep.update(scene=sc, window=tuple(window))
    else:
        log("preview: 3D scene updated in place")
    try:
        shots = [("light", "overview", "venue, light (compensation on), frustums, light paths"),
                 ("light", "viewer", "from the viewer (3D), compensation on"),
                 ("light_raw", "viewer", "from the viewer (3D), compensation off")]
        for layer, cam, title in shots:
            log(f"preview: render {title}")
            panels.append((title, sc.shot(layer, cam)))
        enc = lambda x: np.clip(x, 0, 1) ** (1 / GAMMA)  # noqa: E731
        panels += [
            (f"audience view ({a['model']}), simulated light, compensated", enc(a["sim_comp"])),
            ("intended content from the viewer", enc(a["direct"])),
            (f"|error| compensated: mean {_fmt(e['compensated']['mean_abs'], 4)}, PSNR {_fmt(e['compensated']['psnr_db'])} dB",
             _err_img(np.where(a["mask"][..., None], a["err_comp"], 0))),
            ("audience view, compensation off", enc(a["sim_raw"])),
            (f"|error| uncompensated: mean {_fmt(e['uncompensated']['mean_abs'], 4)}, PSNR {_fmt(e['uncompensated']['psnr_db'])} dB",
             _err_img(np.where(a["mask"][..., None], a["err_raw"], 0))),
        ]
        if diff is not None:
            name, d = diff
            m = float(np.max(np.abs(d))) or 1.0
            panels.append((f"what '{name}' contributes (light with - without, /{m:.3g})",
                           matplotlib.colormaps["coolwarm"](0.5 + 0.5 * np.max(d, axis=-1) / m)[..., :3]))
        else:
            panels.append(("overlap count", sc.shot("overlap", "overview", rays=False)))
        for layer in ("px_per_deg", "px_per_m", "stretch", "incidence_deg", "blend", "illuminance"):
            log(f"preview: render quality map {layer}")
            panels.append((scene3d.LAYERS[layer], sc.shot(layer, "overview", rays=False)))
    finally:
        if keep is None:
            sc.close()
    title = (f"vstk preview: {prev.venue.name} - viewer at ({', '.join(f'{x:g}' for x in prev.eye)}) - "
             f"effects: {', '.join(sorted(prev.active)) or 'none'} - simulated at {prev.scale:g}x resolution")
    sheet = collage(panels, table_rows(prev.table), title, cell=tuple(window))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        sheet.save(tmp, format="PNG", compress_level=1 if keep is not None else 6)
    return path


def _to_uint8(img) -> np.ndarray:
    img = np.asarray(img)
    if img.dtype == np.uint8:
        return np.ascontiguousarray(img[..., :3])
    return (255.0 * np.clip(img[..., :3], 0.0, 1.0) + 0.5).astype(np.uint8)


def _fit(img: np.ndarray, box) -> np.ndarray:
    """``img`` scaled to fit ``box = (W, H)`` with its aspect kept (area means down, nearest up)."""
    import cv2

    h, w = img.shape[:2]
    k = min(box[0] / w, box[1] / h)
    size = (max(1, round(w * k)), max(1, round(h * k)))
    if size == (w, h):
        return img
    return cv2.resize(img, size, interpolation=cv2.INTER_AREA if k < 1 else cv2.INTER_NEAREST)


def _clip_text(draw, text, font, width) -> str:
    if draw.textlength(text, font=font) <= width:
        return text
    while text and draw.textlength(text + "...", font=font) > width:
        text = text[:-1]
    return text + "..."


def collage(panels, rows, title, *, cell=(560, 420), cols: int = 3):
    """The contact sheet of the PNG (a ``PIL.Image``): ``title`` on top, ``panels`` (``(title, picture)``,
    pictures uint8 or float in [0, 1]) in ``cols`` columns of ``cell``-sized boxes, each picture
    scaled to fit with its aspect kept, then the figures ``rows`` (header first) as a table.

    Composed directly with Pillow (no plotting library's layout engine: a 1.5 s matplotlib figure per
    ``--watch`` update became ~0.1 s)."""
    from PIL import Image, ImageDraw, ImageFont

    font = ImageFont.load_default(size=13)
    bold = ImageFont.load_default(size=15)
    small = ImageFont.load_default(size=12)
    title_h, top_h, row_h, pad = 22, 30, 20, 8
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    widths = [max(probe.textlength(r[c] or "projector", font=small) for r in rows) + 2 * pad
              for c in range(len(rows[0]))] if rows else []
    n_rows = -(-len(panels) // cols)
    width = max(cols * cell[0], int(sum(widths)) + 2 * pad)
    table_h = (len(rows) * row_h + 2 * pad) if rows else 0
    height = top_h + n_rows * (title_h + cell[1]) + table_h
    sheet = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(sheet)
    draw.text((width / 2, top_h / 2), _clip_text(draw, title, bold, width - 2 * pad), fill="black", font=bold,
              anchor="mm")
    x_off = (width - cols * cell[0]) // 2
    for k, (t, img) in enumerate(panels):
        x0 = x_off + (k % cols) * cell[0]
        y0 = top_h + (k // cols) * (title_h + cell[1])
        draw.text((x0 + cell[0] / 2, y0 + title_h / 2), _clip_text(draw, t, font, cell[0] - 2 * pad), fill="black",
                  font=font, anchor="mm")
        pic = _fit(_to_uint8(img), cell)
        sheet.paste(Image.fromarray(pic), (x0 + (cell[0] - pic.shape[1]) // 2, y0 + title_h + (cell[1] - pic.shape[0]) // 2))
    if rows:
        y = top_h + n_rows * (title_h + cell[1]) + pad
        x0 = (width - int(sum(widths))) // 2
        draw.rectangle((x0, y, x0 + int(sum(widths)), y + row_h), fill="#e8e8e8")
        for i, r in enumerate(rows):
            x = x0
            for c, text in enumerate(r):
                draw.text((x + widths[c] / 2, y + row_h / 2), (text or "projector") if i == 0 else text, fill="black",
                          font=small, anchor="mm")
                x += widths[c]
            draw.line((x0, y + row_h, x0 + int(sum(widths)), y + row_h), fill="#b0b0b0")
            y += row_h
    return sheet


def write_summary(prev, path, extra=None) -> Path:
    path = Path(path)
    atomic_write_text(path, json.dumps(summary(prev, extra), indent=2, default=float) + "\n")
    return path
