"""04: the bake-cache hashes of a venue: one per projector plus one per shared part.

Editing a surface changes the ``surfaces`` hash only; moving a projector changes its own hash.
"""

from toolkit.venue import DEFAULT_VENUE, load_venue
from toolkit.venue.hashing import venue_hash_parts

parts = venue_hash_parts(load_venue(DEFAULT_VENUE))
for name, digest in parts["projectors"].items():
    print(f"projector {name}: {digest[:16]}")
for key in ("surfaces", "mirrors", "viewer", "content", "effects"):
    print(f"{key}: {parts[key][:16]}")
