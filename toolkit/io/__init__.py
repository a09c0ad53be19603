"""File IO shared by the stages: float EXR passes, pictures, and atomic writes."""

from toolkit.io.atomic import atomic_path, atomic_write_bytes, atomic_write_text
from toolkit.io.exr import read_exr, write_exr
from toolkit.io.images import read_image, write_image

__all__ = [
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "read_exr",
    "write_exr",
    "read_image",
    "write_image",
]
