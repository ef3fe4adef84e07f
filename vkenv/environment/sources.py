"""The environment source registry: one `EnvironmentSource` class a kind of input, the
first in `SOURCES` that recognises a source loads it (`load_environment`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..envdata import CubeFaces, Equirect
from ..errors import ImageError, not_a_file
from ..images import HDR_SUFFIXES, LDR_SUFFIXES, image_size, read_image
from .layouts import _resolve, _rgba, face_paths, folder_faces, load_faces, split_layout
from .skies import PROCEDURAL, procedural_faces


class EnvironmentSource:
    """One kind of environment input: it says whether it recognises a scene's ``source``
    value, and loads it into host data. `SOURCES` is the one list, tried in order; a new
    format (a cross, a strip, KTX2, a numpy array) is one class added to it."""

    name = ""
    description = ""

    def recognises(self, source: Any) -> bool:
        raise NotImplementedError

    def load(self, source: Any, base: Path | None, size: int) -> CubeFaces | Equirect:
        raise NotImplementedError


class ProceduralSource(EnvironmentSource):
    name, description = "procedural", "a built-in sky: " + ", ".join(PROCEDURAL)

    def recognises(self, source: Any) -> bool:
        return isinstance(source, str) and source in PROCEDURAL

    def load(self, source: Any, base: Path | None, size: int) -> CubeFaces:
        return procedural_faces(source, size)


class FaceListSource(EnvironmentSource):
    name, description = "face list", "six face files in the order +X, -X, +Y, -Y, +Z, -Z"

    def recognises(self, source: Any) -> bool:
        return isinstance(source, (list, tuple))

    def load(self, source: Any, base: Path | None, size: int) -> CubeFaces:
        bad = [p for p in source if not isinstance(p, (str, os.PathLike))]
        if bad:
            raise ImageError(f"environment: a list of faces holds file names, not {bad[0]!r}")
        return load_faces([_resolve(p, base) for p in source])


class FacePatternSource(EnvironmentSource):
    name, description = "face pattern", "a file pattern with {face} for px, nx, py, ny, pz, nz"

    def recognises(self, source: Any) -> bool:
        return isinstance(source, str) and "{face}" in source

    def load(self, source: Any, base: Path | None, size: int) -> CubeFaces:
        return load_faces(face_paths(source, base))


class FolderSource(EnvironmentSource):
    name, description = "face folder", "a folder of six faces (px/posx/right/+x ..., any case)"

    def recognises(self, source: Any) -> bool:
        return isinstance(source, str) and (source.endswith(("/", "\\")) or Path(source).is_dir())

    def load(self, source: Any, base: Path | None, size: int) -> CubeFaces:
        folder = _resolve(source, base)
        if not folder.is_dir():
            raise ImageError(f"{folder}: no such folder of cube faces")
        return load_faces(folder_faces(folder))


class ImageFileSource(EnvironmentSource):
    name, description = (
        "image file",
        "one image: an equirect (2:1), a cross (4:3, 3:4) or a strip (6:1, 1:6)",
    )

    def recognises(self, source: Any) -> bool:
        return isinstance(source, str) and Path(source).suffix.lower() in (
            LDR_SUFFIXES + HDR_SUFFIXES
        )

    def load(self, source: Any, base: Path | None, size: int) -> CubeFaces | Equirect:
        from .. import budget

        path = _resolve(source, base)
        # decoding and what is made of it, against the budget before any pixel is decoded
        w, h = image_size(path)
        need = budget.environment_image_bytes(w, h, size, path.suffix.lower() in HDR_SUFFIXES)
        budget.check(str(path), need, f"a {w}x{h} environment image")
        return split_layout(read_image(path), path.name, size)


class Ktx2Source(EnvironmentSource):
    name, description = "KTX2 file", "a KTX 2.0 cube map (uncompressed rgba8, rgba16f, rgba32f)"

    def recognises(self, source: Any) -> bool:
        return isinstance(source, str) and Path(source).suffix.lower() == ".ktx2"

    def load(self, source: Any, base: Path | None, size: int) -> CubeFaces:
        from ..ktx2 import read_cube

        path = _resolve(source, base)
        levels, fmt = read_cube(path)
        faces = levels[0]
        if fmt == "rgba8":  # UNORM: linear 8-bit values
            faces = faces.astype(np.float32) / 255.0
        elif fmt != "rgba8-srgb":
            faces = faces.astype(np.float32)
        return CubeFaces(np.ascontiguousarray(faces), path.name)


class ArraySource(EnvironmentSource):
    name, description = (
        "numpy array",
        "(6, N, N, 3|4) faces or one (H, W, 3|4) image as above; uint8 sRGB or float linear",
    )

    def recognises(self, source: Any) -> bool:
        # nested lists of numbers are an array too (a list of file names is not)
        nested = isinstance(source, (list, tuple)) and not any(
            isinstance(x, (str, os.PathLike)) for x in source
        )
        return isinstance(source, np.ndarray) or nested

    def load(self, source: Any, base: Path | None, size: int) -> CubeFaces | Equirect:
        from .. import budget

        try:
            a = np.asarray(source)
        except (ValueError, TypeError) as exc:
            raise ImageError(f"environment array: not an array of numbers ({exc})") from None
        if a.ndim not in (3, 4) or a.shape[-1] not in (3, 4) or a.size == 0:
            raise ImageError(
                f"environment array: expected (6, N, N, 3|4) faces or an (H, W, 3|4) image, "
                f"got shape {a.shape}"
            )
        if a.dtype != np.uint8 and not np.issubdtype(a.dtype, np.floating):
            raise ImageError(f"environment array: uint8 (sRGB) or float (linear), got {a.dtype}")
        hdr = a.dtype != np.uint8
        need = budget.array_environment_bytes(a.shape, hdr)
        budget.check("environment array", need, f"a {'x'.join(map(str, a.shape))} array")
        if hdr:
            a = a.astype(np.float32)
        if a.ndim == 4:
            if a.shape[0] != 6 or a.shape[1] != a.shape[2]:
                raise ImageError(f"environment array: faces must be (6, N, N, C), got {a.shape}")
            return CubeFaces(np.ascontiguousarray(np.stack([_rgba(f) for f in a])), "array")
        return split_layout(a, "array", size)


SOURCES: tuple[EnvironmentSource, ...] = (
    ArraySource(),
    ProceduralSource(),
    FaceListSource(),
    FacePatternSource(),
    FolderSource(),
    Ktx2Source(),
    ImageFileSource(),
)


def equirect_header(source: Any, base: Path | None = None) -> tuple[int, bool] | None:
    """(width, HDR) of ``source`` when it is one equirect image (2:1; a file's from its
    header, nothing decoded), else None."""
    if isinstance(source, np.ndarray):  # (H, W, C) is an image; other shapes are not
        if source.ndim != 3 or source.shape[1] != 2 * source.shape[0]:
            return None
        return source.shape[1], source.dtype != np.uint8
    if not ImageFileSource().recognises(source):
        return None
    path = _resolve(source, base)
    try:
        w, h = image_size(path)
    except (ImageError, OSError):  # the load says what is wrong with it
        return None
    return (w, path.suffix.lower() in HDR_SUFFIXES) if w == 2 * h else None


def load_environment(
    source: str | list[str], base: Path | None = None, size: int = 256
) -> CubeFaces | Equirect:
    """Resolve an environment source with the first of `SOURCES` that recognises it.

    Parameters
    ----------
    source : a procedural name (see `PROCEDURAL`), a face pattern containing ``{face}``,
        a list of six face files (+X, -X, +Y, -Y, +Z, -Z), or one equirect image file.
    base : folder that relative paths are relative to (the scene file's).
    size : face size for procedural environments (file faces keep their own size).
    """
    for kind in SOURCES:
        if kind.recognises(source):
            return kind.load(source, base, size)
    path = _resolve(source, base) if isinstance(source, str) else None
    if path is not None and path.exists() and not path.is_dir():
        raise ImageError(f"{source}: {not_a_file(path)}")
    raise ImageError(
        f"{source}: not a procedural environment ({', '.join(PROCEDURAL)}), a face pattern "
        "with {face}, a folder of faces, or an image file"
    )
