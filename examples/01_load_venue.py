"""01: load the built-in default venue and print what it holds.

Run: .venv/bin/python examples/01_load_venue.py [VENUE]
"""

import sys

from toolkit.venue import DEFAULT_VENUE, load_venue

venue = load_venue(sys.argv[1] if len(sys.argv) > 1 else DEFAULT_VENUE)
print(f"venue {venue.name!r} from {venue.source_path}")
for s in venue.surfaces:
    print(f"  surface {s.name}: {s.type}")
for m in venue.mirrors:
    print(f"  mirror {m.name}: {m.type}")
for p in venue.projectors:
    w, h = p.resolution
    via = f" via mirror {p.mirror}" if p.mirror else ""
    print(f"  projector {p.name}: {w}x{h}, {p.lens.type} lens{via}")
print("  effects:", ", ".join(sorted(venue.effects)))
