"""Environment sources: six face images, an equirect image, or a procedural sky.

Each kind of input is one `EnvironmentSource` class in the `SOURCES` registry;
`load_environment` turns a source value into host data the GPU layer uploads:
either six faces (`CubeFaces`) or one equirectangular image (`Equirect`) that the GPU
converts to a cube. LDR data stays 8-bit sRGB-encoded; HDR data is linear float32.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import numpy as np

from . import cubemap
from .colour import linear_to_srgb
from .envdata import CubeFaces, Equirect, shrink_equirect, shrink_factor
from .errors import ImageError, not_a_file
from .images import HDR_SUFFIXES, LDR_SUFFIXES, image_size, read_image

__all__ = [
    "PROCEDURAL",
    "SOURCES",
    "CubeFaces",
    "EnvironmentSource",
    "Equirect",
    "load_environment",
]

PROCEDURAL = {
    "sky": "LDR sky: blue gradient, coloured posts on the horizon, checkered ground",
    "sky-hdr": "HDR sky with a small sun 10^4 times brighter than the sky",
    "axes": "six solid colours, one per face (+X red, -X cyan, +Y green, -Y magenta, "
    "+Z blue, -Z yellow): shows which face a reflection reads",
    "checker": "a sharp latitude-longitude checkerboard of 24 x 12 cells: every blur shows",
    "suns": "the sky with three small bright sources of different sizes and brightness "
    "(radius 0.5, 1.5 and 4 degrees; 10^5, 10^4 and 10^3 times the sky)",
    "studio": "an HDR photo studio: a dim grey room, three large softboxes (key, fill and a "
    "rim strip, 10^2 to 10^3 times the walls) and one bare bulb (10^5): bright areas of "
    "thousands of texels beside a small source",
    "room": "a room 8 x 4 x 8 m seen from (0, 1, 0): tiled floor, a window, a door, a ceiling "
    "light, a 1 m grid on the walls; a local environment (ROOM_BOX: use it with "
    "environment.box_min, box_max and capture, assets/scenes/room.toml)",
}

HDR_PROCEDURAL = ("sky-hdr", "suns", "studio")

# The `studio`'s softboxes: centre azimuth (degrees from -Z towards +X) and elevation,
# half-width and half-height in degrees, linear RGB radiance; and its bulb: direction,
# angular radius, radiance. The walls are about 0.05.
SOFTBOXES = (
    (-40.0, 25.0, 22.0, 14.0, (40.0, 38.0, 35.0)),  # key: warm, large, above left
    (55.0, 10.0, 16.0, 16.0, (6.0, 6.5, 7.5)),  # fill: cool, square, right
    (170.0, 20.0, 4.0, 25.0, (60.0, 60.0, 60.0)),  # rim: a tall strip behind
)
BULB = ((0.2, 0.9, 0.38), 0.8, (5.0e3, 4.6e3, 3.8e3))

# The sources of `suns`: unit direction, angular radius in degrees, radiance over the
# zenith sky's mean. Different sizes, so a lobe is narrower than some and wider than others.
SUNS = (
    ((0.5, 0.55, 0.67), 0.5, 1.0e5),
    ((-0.6, 0.35, 0.72), 1.5, 1.0e4),
    ((0.1, 0.8, -0.6), 4.0, 1.0e3),
)
SHIPPED_SIZE = 256

# The `room` environment's box (lowest and highest corner, metres) and the point it is
# seen from: a scene that uses it as a local environment gives these as
# environment.box_min, box_max and capture.
ROOM_BOX = ((-4.0, -1.0, -4.0), (4.0, 3.0, 4.0))
ROOM_CAPTURE = (0.0, 1.0, 0.0)

# The `axes` face colours, sRGB 8-bit, in face order.
AXES_COLOURS = ((255, 0, 0), (0, 255, 255), (0, 255, 0), (255, 0, 255), (0, 0, 255), (255, 255, 0))


def assets_dir() -> Path:
    """The shipped assets: ``vkenv/_assets`` in a wheel, ``assets/`` in a checkout."""
    here = Path(__file__).resolve().parent
    packaged = here / "_assets"
    return packaged if packaged.is_dir() else here.parent / "assets"


def _rgba(a: np.ndarray) -> np.ndarray:
    if a.shape[-1] == 4:
        return a
    alpha = np.full((*a.shape[:-1], 1), 255 if a.dtype == np.uint8 else 1.0, a.dtype)
    return np.concatenate([a, alpha], axis=-1)


def procedural_radiance(name: str, d: np.ndarray) -> np.ndarray:
    """Linear RGB radiance of a procedural environment in directions ``d`` (..., 3)."""
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    y = d[..., 1]
    if name == "axes":
        face = cubemap.select_face(d)
        srgb = np.asarray(AXES_COLOURS, np.float64)[face] / 255.0
        return np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    if name == "room":
        return _room_radiance(d)
    if name == "studio":
        return _studio_radiance(d)
    if name == "checker":
        u, v = cubemap.direction_to_equirect_uv(d)
        cell = (np.floor(u * 24) + np.floor(v * 12)) % 2
        return np.where(
            cell[..., None] > 0, np.array([0.9, 0.9, 0.85]), np.array([0.02, 0.03, 0.06])
        )
    up = np.clip(y, 0.0, 1.0)[..., None]
    zenith, horizon = np.array([0.10, 0.25, 0.65]), np.array([0.65, 0.78, 0.95])
    sky = horizon + (zenith - horizon) * up**0.6
    # Ground: a checkerboard on the plane y = -1, fading into haze at the horizon.
    below = np.minimum(y, -1e-6)
    gx, gz = d[..., 0] / -below, d[..., 2] / -below
    checker = ((np.floor(gx) + np.floor(gz)) % 2)[..., None]
    ground = np.where(checker > 0, np.array([0.55, 0.52, 0.45]), np.array([0.08, 0.08, 0.09]))
    haze = np.clip(-y / 0.15, 0.0, 1.0)[..., None]
    ground = horizon * 0.6 + (ground - horizon * 0.6) * haze
    rgb = np.where((y >= 0)[..., None], sky, ground)
    # Eight coloured posts standing on the horizon, so rotations and seams are visible.
    az = np.degrees(np.arctan2(d[..., 0], -d[..., 2])) % 360.0
    post = (np.abs((az + 22.5) % 45.0 - 22.5) < 2.5) & (y > -0.02) & (y < 0.22)
    hue = np.floor(((az + 22.5) % 360.0) / 45.0).astype(int)
    colours = np.array(
        [
            [0.9, 0.1, 0.1],
            [0.9, 0.5, 0.05],
            [0.85, 0.85, 0.1],
            [0.1, 0.7, 0.15],
            [0.05, 0.6, 0.7],
            [0.1, 0.2, 0.85],
            [0.5, 0.1, 0.75],
            [0.95, 0.95, 0.95],
        ]
    )
    rgb = np.where(post[..., None], colours[hue], rgb)
    if name == "sky":
        return rgb
    if name == "sky-hdr":
        sun_dir = np.array([0.5, 0.55, 0.67])  # behind the default camera: mirrors show it
        sun_dir /= np.linalg.norm(sun_dir)
        cos_sun = d @ sun_dir
        # A disc of about 1.5 degrees radius at 10^4 times the zenith sky.
        sun = (cos_sun > np.cos(np.radians(1.5)))[..., None] * 1.0e4 * zenith.mean()
        return rgb + sun
    if name == "suns":
        out = rgb.copy()
        for direction, radius, scale in SUNS:
            axis = np.asarray(direction) / np.linalg.norm(direction)
            disc = (d @ axis > np.cos(np.radians(radius)))[..., None]
            out = out + disc * scale * zenith.mean()
        return out
    raise ImageError(
        f"unknown procedural environment {name!r}; expected one of {', '.join(PROCEDURAL)}"
    )


def procedural_faces(name: str, size: int) -> CubeFaces:
    """Six faces of ``size`` of a procedural environment (2x2 supersampled, except `axes`).

    At the shipped size (`SHIPPED_SIZE`) the faces are read from ``assets/env/<name>/``,
    which `tools/make_assets.py` writes with this same function (a test keeps them equal).
    """
    if name not in PROCEDURAL:
        raise ImageError(
            f"unknown procedural environment {name!r}; expected one of {', '.join(PROCEDURAL)}"
        )
    shipped = shipped_faces(name) if size == SHIPPED_SIZE else None
    if shipped is not None:
        return shipped
    from . import budget

    hdr = name in HDR_PROCEDURAL
    budget.check("environment.size", budget.sky_bytes(size, hdr), f"a {size}² procedural sky")
    return _generated(name, size)


@functools.lru_cache(maxsize=4)
def _generated(name: str, size: int) -> CubeFaces:
    """Generated faces, kept for the next renderer of the same sky in this process (a 512²
    sky takes seconds). At most four are kept (a 1024² HDR sky is 100 MiB); they are
    read-only, since every caller shares them."""
    faces = generate_faces(name, size)
    faces.faces.flags.writeable = False
    return faces


def _studio_radiance(d: np.ndarray) -> np.ndarray:
    """The `studio` along unit ``d``: walls brightening gently upwards, a darker floor,
    `SOFTBOXES` and `BULB` (linear RGB)."""
    y = d[..., 1]
    az = np.degrees(np.arctan2(d[..., 0], -d[..., 2]))
    el = np.degrees(np.arcsin(np.clip(y, -1.0, 1.0)))
    out = (0.035 + 0.03 * np.clip(y, 0, 1))[..., None] * np.array([1.0, 1.0, 0.95])
    out = np.where((y < -0.15)[..., None], np.array([0.02, 0.018, 0.016]), out)
    for a0, e0, hw, hh, rgb in SOFTBOXES:
        da = (az - a0 + 180.0) % 360.0 - 180.0
        inside = (np.abs(da) < hw) & (np.abs(el - e0) < hh)
        out = np.where(inside[..., None], np.asarray(rgb), out)
    axis, radius, rgb = BULB
    axis = np.asarray(axis) / np.linalg.norm(axis)
    bulb = d @ axis > np.cos(np.radians(radius))
    return np.where(bulb[..., None], np.asarray(rgb), out)


def _room_radiance(d: np.ndarray) -> np.ndarray:
    """What `ROOM_CAPTURE` sees along unit ``d``: the point where the ray leaves
    `ROOM_BOX`, coloured by the surface it is on (linear RGB, at most 1)."""
    lo, hi, c = (np.asarray(v, np.float64) for v in (*ROOM_BOX, ROOM_CAPTURE))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.maximum((hi - c) / d, (lo - c) / d)
    t = np.where(np.isfinite(t), t, np.inf)
    axis = np.argmin(t, axis=-1)
    q = c + d * np.min(t, axis=-1, keepdims=True)
    x, y, z = q[..., 0], q[..., 1], q[..., 2]
    # floor: 1 m tiles of two woods, thin dark joints
    tile = (np.floor(x) + np.floor(z)) % 2
    floor = np.where(tile[..., None] > 0, [0.42, 0.27, 0.15], [0.22, 0.13, 0.07])
    joint = (np.abs(x - np.round(x)) < 0.02) | (np.abs(z - np.round(z)) < 0.02)
    floor = np.where(joint[..., None], [0.05, 0.04, 0.03], floor)
    # ceiling: off-white with a bright panel light in the middle
    light = (np.abs(x) < 1.2) & (np.abs(z) < 0.6)
    ceiling = np.where(light[..., None], [1.0, 1.0, 1.0], [0.62, 0.62, 0.6])
    # walls: one tint each, a 1 m grid, a dark skirting; a window on -Z, a door on +Z
    across = np.where(axis == 0, z, x)
    tint = np.empty(d.shape)
    tint[:] = [0.55, 0.55, 0.55]  # +Z
    tint[(axis == 0) & (d[..., 0] > 0)] = [0.35, 0.45, 0.6]  # +X: blue-grey
    tint[(axis == 0) & (d[..., 0] <= 0)] = [0.6, 0.4, 0.28]  # -X: terracotta
    tint[(axis == 2) & (d[..., 2] < 0)] = [0.45, 0.5, 0.38]  # -Z: sage
    grid = (np.abs(across - np.round(across)) < 0.015) | (np.abs(y - np.round(y)) < 0.015)
    wall = np.where(grid[..., None], tint * 0.55, tint)
    wall = np.where((y < -0.85)[..., None], [0.08, 0.08, 0.08], wall)
    window = (axis == 2) & (d[..., 2] < 0) & (np.abs(x) < 1.6) & (y > 0.4) & (y < 2.4)
    pane = 0.55 + 0.4 * np.clip((y - 0.4) / 2.0, 0, 1)[..., None] * np.array([0.0, 0.3, 0.8])
    frame_bar = (np.abs(x) < 0.04) | (np.abs(y - 1.4) < 0.04)
    wall = np.where(window[..., None], np.where(frame_bar[..., None], 0.9, pane), wall)
    door = (axis == 2) & (d[..., 2] > 0) & (np.abs(x - 1.5) < 0.5) & (y < 1.2)
    wall = np.where(door[..., None], [0.3, 0.17, 0.08], wall)
    flat = np.where((d[..., 1] < 0)[..., None], floor, ceiling)
    return np.where((axis == 1)[..., None], flat, wall)


def shipped_faces(name: str) -> CubeFaces | None:
    """The faces shipped in the package's assets, or None where they are not installed."""
    folder = assets_dir() / "env" / name
    suffix = ".exr" if name in HDR_PROCEDURAL else ".png"
    paths = [folder / f"{f}{suffix}" for f in cubemap.FACE_NAMES]
    if not all(p.is_file() for p in paths):
        return None
    faces = load_faces(paths)
    return CubeFaces(faces.faces, name)


def generate_faces(name: str, size: int) -> CubeFaces:
    """Compute a procedural environment's faces (about 1 s for 256² on one core), a band of
    rows at a time, each band encoded (sRGB 8-bit, or float32 for HDR) as it is made, so
    the float64 work is bounded (some 6 MiB a band) and the whole cube is held only in its
    final format (`vkenv.budget.sky_bytes`); with a progress bar."""
    from .progress import progress

    hdr = name in HDR_PROCEDURAL
    ss = 2 if name != "axes" else 1
    n = size * ss
    out = np.empty((6, size, size, 4), np.float32 if hdr else np.uint8)
    out[..., 3] = 1.0 if hdr else 255
    rows = max(ss, (2**18 // n) // ss * ss)  # supersampled rows a band
    c = (np.arange(n) + 0.5) / n
    with progress(6 * n, f"sky {name} {size}²", unit="row") as bar:
        for f in range(6):
            for r0 in range(0, n, rows):
                t, s = np.meshgrid(c[r0 : r0 + rows], c, indexing="ij")
                band = procedural_radiance(name, cubemap.face_st_to_direction(f, s, t))
                k = band.shape[0] // ss
                lin = band.reshape(k, ss, size, ss, 3).mean(axis=(1, 3))
                rgb = lin if hdr else np.round(linear_to_srgb(lin) * 255.0)
                out[f, r0 // ss : r0 // ss + k, :, :3] = rgb
                bar.update(band.shape[0])
    return CubeFaces(out, name)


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
    from . import budget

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
        from . import budget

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
        from .ktx2 import read_cube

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
        from . import budget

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
