"""Reading and writing image files: PNG/JPEG (sRGB), Radiance .hdr, OpenEXR and TIFF
(linear).

Three concerns, a module each: `vkenv.images.read` decodes (bounded before any big
allocation), `vkenv.images.output` writes atomically (a failure never leaves a partial
file or clobbers an old one), `vkenv.images.encode` encodes pictures into files.
"""

from __future__ import annotations

from .encode import (
    JPEG_QUALITY,
    PNG_LEVEL,
    encode_png,
    encode_rgbe,
    png_bytes,
    write_float,
    write_image,
    write_jpeg,
    write_png,
)
from .output import (
    DURABILITY,
    OutputSet,
    atomic_write,
    check_writable,
    missing_folders_made,
    write_file,
)
from .read import (
    AOV_OUTPUT_SUFFIXES,
    EIGHT_BIT_SUFFIXES,
    FLOAT_OUTPUT_SUFFIXES,
    HDR_SUFFIXES,
    LDR_SUFFIXES,
    MAX_PIXELS,
    RGBE_HEADER_BYTES,
    image_size,
    read_image,
    read_rgbe,
)

__all__ = [
    "AOV_OUTPUT_SUFFIXES",
    "DURABILITY",
    "EIGHT_BIT_SUFFIXES",
    "FLOAT_OUTPUT_SUFFIXES",
    "HDR_SUFFIXES",
    "JPEG_QUALITY",
    "LDR_SUFFIXES",
    "MAX_PIXELS",
    "PNG_LEVEL",
    "RGBE_HEADER_BYTES",
    "OutputSet",
    "atomic_write",
    "check_writable",
    "encode_png",
    "encode_rgbe",
    "image_size",
    "missing_folders_made",
    "png_bytes",
    "read_image",
    "read_rgbe",
    "write_file",
    "write_float",
    "write_image",
    "write_jpeg",
    "write_png",
]
