"""Environment sources: six face images, an equirect image, or a procedural sky.

Each kind of input is one `EnvironmentSource` class in the `SOURCES` registry
(`vkenv.environment.sources`); the procedural skies are the `SKIES` registry
(`vkenv.environment.skies`); face files and image layouts are read by
`vkenv.environment.layouts`.
`load_environment` turns a source value into host data the GPU layer uploads:
either six faces (`CubeFaces`) or one equirectangular image (`Equirect`) that the GPU
converts to a cube. LDR data stays 8-bit sRGB-encoded; HDR data is linear float32.
"""

from __future__ import annotations

from ..envdata import CubeFaces, Equirect
from .layouts import FACE_SCHEMES, LAYOUTS, face_paths, folder_faces, load_faces, split_layout
from .skies import (
    AXES_COLOURS,
    BULB,
    HDR_PROCEDURAL,
    PROCEDURAL,
    ROOM_BOX,
    ROOM_CAPTURE,
    SHIPPED_SIZE,
    SKIES,
    SOFTBOXES,
    SUNS,
    Sky,
    assets_dir,
    generate_faces,
    procedural_faces,
    procedural_radiance,
    shipped_faces,
)
from .sources import SOURCES, EnvironmentSource, equirect_header, load_environment

__all__ = [
    "AXES_COLOURS",
    "BULB",
    "FACE_SCHEMES",
    "HDR_PROCEDURAL",
    "LAYOUTS",
    "PROCEDURAL",
    "ROOM_BOX",
    "ROOM_CAPTURE",
    "SHIPPED_SIZE",
    "SKIES",
    "SOFTBOXES",
    "SOURCES",
    "SUNS",
    "CubeFaces",
    "EnvironmentSource",
    "Equirect",
    "Sky",
    "assets_dir",
    "equirect_header",
    "face_paths",
    "folder_faces",
    "generate_faces",
    "load_environment",
    "load_faces",
    "procedural_faces",
    "procedural_radiance",
    "shipped_faces",
    "split_layout",
]
