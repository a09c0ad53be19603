"""``vstk validate VENUE``: check a venue file and every file it references; exit 0 or 2."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def validate_venue(path: Path):
    """Load the venue and build every surface and mirror mesh (catches malformed mesh files)."""
    from toolkit.venue import load_venue
    from toolkit.venue.geometry import venue_meshes

    venue = load_venue(path)
    venue_meshes(venue)
    return venue


def register(app: typer.Typer) -> None:
    @app.command("validate")
    def validate(
        venue: Optional[Path] = typer.Argument(None, help="venue file (.yaml/.yml/.json); default: the built-in mirror-dome"),
    ) -> None:
        """Validate a venue file; prints one line, exits 0 when valid and 2 otherwise."""
        from toolkit.venue import default_venue_path

        path = venue if venue is not None else default_venue_path()
        v = validate_venue(path)
        typer.echo(f"{path}: OK: venue {v.name!r}: {len(v.projectors)} projector(s), {len(v.surfaces)} surface(s), "
                   f"{len(v.mirrors)} mirror(s)")
