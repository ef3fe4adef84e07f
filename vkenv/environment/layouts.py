"""Environments in files: six face images (named by a pattern, listed, or in a folder) and
one image holding them all (an equirect, a cross or a strip: `LAYOUTS`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import cubemap
from ..envdata import CubeFaces, Equirect, shrink_equirect, shrink_factor
from ..errors import ImageError
from ..images import HDR_SUFFIXES, LDR_SUFFIXES, image_size, read_image


def _rgba(a: np.ndarray) -> np.ndarray:
    if a.shape[-1] == 4:
        return a
    alpha = np.full((*a.shape[:-1], 1), 255 if a.dtype == np.uint8 else 1.0, a.dtype)
    return np.concatenate([a, alpha], axis=-1)


# Face-name schemes, each in layer order +X, -X, +Y, -Y, +Z, -Z; matched case-insensitively.
# right/left/top/bottom/front/back is three.js's and Unity's order for the same faces.
FACE_SCHEMES = (
    cubemap.FACE_NAMES,
    ("posx", "negx", "posy", "negy", "posz", "negz"),
    ("right", "left", "top", "bottom", "front", "back"),
    ("+x", "-x", "+y", "-y", "+z", "-z"),
)


def face_paths(pattern: str, base: Path | None = None) -> list[Path]:
    """The six face files of a pattern holding ``{face}``: the first of `FACE_SCHEMES`
    whose six names all exist (any case), else the px ... nz names."""
    listings: dict[Path, dict[str, Path]] = {}

    def existing(path: Path) -> Path | None:
        if path.is_file():
            return path
        if path.parent not in listings:  # each folder listed once, not once a face
            try:
                files = [p for p in path.parent.iterdir() if p.is_file()]
            except OSError:
                files = []
            listings[path.parent] = {p.name.lower(): p for p in files}
        return listings[path.parent].get(path.name.lower())

    for scheme in FACE_SCHEMES:
        found = [existing(_resolve(pattern.replace("{face}", f), base)) for f in scheme]
        if all(found):
            return found  # type: ignore[return-value]
    return [_resolve(pattern.replace("{face}", f), base) for f in cubemap.FACE_NAMES]


def folder_faces(folder: Path) -> list[Path]:
    """The six face images of a folder, named by one of `FACE_SCHEMES` (any case)."""
    named: dict[str, list[Path]] = {}
    for p in sorted(folder.iterdir()):
        if p.is_file() and p.suffix.lower() in LDR_SUFFIXES + HDR_SUFFIXES:
            named.setdefault(p.stem.lower(), []).append(p)
    for scheme in FACE_SCHEMES:
        if all(n in named for n in scheme):
            for n in scheme:  # px.png beside PX.png or px.hdr: which is meant is not known
                if len(named[n]) > 1:
                    files = ", ".join(p.name for p in named[n])
                    raise ImageError(f"{folder}: face {n} is named by {files}; keep one")
            return [named[n][0] for n in scheme]
    schemes = "; ".join(", ".join(s) for s in FACE_SCHEMES)
    raise ImageError(f"{folder}: no six face images named by any of: {schemes}")


# Single-image layouts by aspect (width / height), faces in (row, column) of a grid and
# a rotation in quarter turns: the crosses are seamless in vkenv's face convention
# (docs/conventions.md), the strips hold +X, -X, +Y, -Y, +Z, -Z in order.
LAYOUTS = {
    (4, 3): (
        "horizontal cross",
        (4, 3),
        ((1, 2, 0), (1, 0, 0), (0, 1, 0), (2, 1, 0), (1, 1, 0), (1, 3, 0)),
    ),
    (3, 4): (
        "vertical cross",
        (3, 4),
        ((1, 2, 0), (1, 0, 0), (0, 1, 0), (2, 1, 0), (1, 1, 0), (3, 1, 2)),
    ),
    (6, 1): ("horizontal strip", (6, 1), tuple((0, i, 0) for i in range(6))),
    (1, 6): ("vertical strip", (1, 6), tuple((i, 0, 0) for i in range(6))),
}


def split_layout(img: np.ndarray, where: str, size: int | None = None) -> CubeFaces | Equirect:
    """One image as an equirect (2:1), a cross (4:3, 3:4) or a strip (6:1, 1:6). An HDR
    equirect far wider than a ``size``² cube needs is box-filtered down first
    (`vkenv.envdata.shrink_factor`)."""
    h, w = img.shape[:2]
    if w == 2 * h:
        k = shrink_factor(w, size) if size and img.dtype != np.uint8 else 1
        if k > 1:
            small, bad, neg = shrink_equirect(img, k)
            return Equirect(_rgba(small), where, (bad, neg))
        return Equirect(_rgba(img), where)
    for (aw, ah), (_name, (cols, _rows), cells) in LAYOUTS.items():
        if w * ah == h * aw and w % cols == 0:
            n = w // cols
            faces = [
                np.rot90(img[r * n : (r + 1) * n, c * n : (c + 1) * n], k) for r, c, k in cells
            ]
            return CubeFaces(np.ascontiguousarray(np.stack([_rgba(f) for f in faces])), where)
    raise ImageError(
        f"{where}: a {w}x{h} image is no layout vkenv reads: an equirect is 2:1, a cross "
        "4:3 or 3:4, a strip 6:1 or 1:6 (of square faces)"
    )


def _resolve(p: str | Path, base: Path | None) -> Path:
    p = Path(p).expanduser()
    return p if p.is_absolute() or base is None else base / p


def load_faces(paths: list[Path]) -> CubeFaces:
    """Six face images in layer order; they must be square, equal-sized and of one kind."""
    if len(paths) != 6:
        raise ImageError(f"a cube map needs 6 face images, got {len(paths)}")
    kinds = {Path(p).suffix.lower() in HDR_SUFFIXES for p in paths}
    if len(kinds) > 1:
        raise ImageError("cube faces mix LDR and HDR files: " + ", ".join(map(str, paths)))
    # the six together against the budget, from their headers, before any is decoded
    from .. import budget

    sizes = [image_size(p) for p in paths]
    need = budget.face_files_bytes(sizes, hdr=kinds == {True})
    n = max(w for w, _ in sizes)
    budget.check(str(Path(paths[0]).parent), need, f"six faces of up to {n}²")
    faces = [read_image(p) for p in paths]
    first = faces[0].shape[:2]
    for p, f in zip(paths, faces, strict=True):
        if f.shape[0] != f.shape[1]:
            raise ImageError(f"{p}: cube face is not square ({f.shape[1]}x{f.shape[0]})")
        if f.shape[:2] != first:
            raise ImageError(
                f"{p}: face size {f.shape[1]}x{f.shape[0]} differs from "
                f"{paths[0]} ({first[1]}x{first[0]})"
            )
    return CubeFaces(np.stack([_rgba(f) for f in faces]), Path(paths[0]).name)
