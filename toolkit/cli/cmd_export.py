"""``vstk export VENUE --format bourke|mpcdi -o FILE``: warp mesh / MPCDI package for existing players."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer) -> None:
    @app.command("export")
    def export(
        venue: Optional[Path] = typer.Argument(None, help="venue file; default: the built-in mirror-dome"),
        fmt: str = typer.Option(..., "--format", "-f", help="bourke (.data warp mesh) or mpcdi (2d-profile zip)"),
        out: Path = typer.Option(..., "-o", "--out", help="output file"),
        viewer: Optional[str] = typer.Option(None, "--viewer", help="eye X,Y,Z (m); default: the venue's"),
        content: Optional[str] = typer.Option(None, "--content", help="content model spec (default: fisheye:fov=180 "
                                              "for domes, equirect otherwise)"),
        grid: str = typer.Option("64x36", "--grid", help="warp nodes per projector, NXxNY"),
        bake_dir: Optional[Path] = typer.Option(None, "--bake", help="bake cache folder; default: FILE's folder/bake"),
    ) -> None:
        """Export the venue's warp (and blend x brightness) for Bourke-mesh or MPCDI players."""
        from toolkit.bake.cache import bake_venue
        from toolkit.cli.cmd_maps import parse_xyz
        from toolkit.errors import InputError
        from toolkit.maps.compute import compute_maps
        from toolkit.maps.export import FORMATS, export_venue
        from toolkit.venue import default_venue_path, load_venue

        if fmt not in FORMATS:
            raise InputError(f"--format {fmt!r}: allowed {', '.join(FORMATS)}")
        try:
            nx, ny = (int(x) for x in grid.lower().split("x"))
        except ValueError:
            raise InputError(f"--grid {grid!r}: expected NXxNY, e.g. 64x36") from None
        path = venue if venue is not None else default_venue_path()
        v = load_venue(path)
        eye = parse_xyz(viewer) if viewer is not None else None
        bakes = bake_venue(v, bake_dir or (out.parent / "bake"))
        result = compute_maps(v, bakes, eye)
        written = export_venue(v, result, out, fmt, content=content, grid=(nx, ny))
        for w in result.warnings:
            typer.echo(f"warning: {w}", err=True)
        for p in written:
            typer.echo(f"wrote {p}")
