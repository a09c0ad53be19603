"""The show runtime: per viewer position, content rendered into every projector's map and compensated."""

from toolkit.runtime.frames import ProjectorFrame, VenueRenderer, compensate, write_frames
from toolkit.runtime.session import render_venue

__all__ = ["ProjectorFrame", "VenueRenderer", "compensate", "write_frames", "render_venue"]
