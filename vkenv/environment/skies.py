"""The procedural environments: one `Sky` record each in `SKIES` (name, summary, HDR or not,
radiance along unit directions), their faces generated (2x2 supersampled) or read from the
shipped assets at `SHIPPED_SIZE`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import cubemap
from ..colour import linear_to_srgb, srgb_to_linear
from ..envdata import CubeFaces
from ..errors import ImageError
from .layouts import load_faces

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
    here = Path(__file__).resolve().parent.parent  # the package vkenv/
    packaged = here / "_assets"
    return packaged if packaged.is_dir() else here.parent / "assets"


def procedural_radiance(name: str, d: np.ndarray) -> np.ndarray:
    """Linear RGB radiance of a procedural environment in directions ``d`` (..., 3)."""
    if name not in SKIES:
        raise ImageError(
            f"unknown procedural environment {name!r}; expected one of {', '.join(PROCEDURAL)}"
        )
    return SKIES[name].radiance(d / np.linalg.norm(d, axis=-1, keepdims=True))


def _axes_radiance(d: np.ndarray) -> np.ndarray:
    face = cubemap.select_face(d)
    srgb = np.asarray(AXES_COLOURS, np.float64)[face] / 255.0
    return srgb_to_linear(srgb)


def _checker_radiance(d: np.ndarray) -> np.ndarray:
    u, v = cubemap.direction_to_equirect_uv(d)
    cell = (np.floor(u * 24) + np.floor(v * 12)) % 2
    return np.where(cell[..., None] > 0, np.array([0.9, 0.9, 0.85]), np.array([0.02, 0.03, 0.06]))


# The outdoor sky's zenith colour (the suns' brightness is a multiple of its mean).
ZENITH = np.array([0.10, 0.25, 0.65])


# Its eight posts on the horizon, one colour each 45 degrees of azimuth.
POST_COLOURS = np.array(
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


def _sky_radiance(d: np.ndarray) -> np.ndarray:
    """The LDR outdoor sky: a gradient, a checkered ground fading into haze, and posts."""
    y = d[..., 1]
    up = np.clip(y, 0.0, 1.0)[..., None]
    zenith, horizon = ZENITH, np.array([0.65, 0.78, 0.95])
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
    return np.where(post[..., None], POST_COLOURS[hue], rgb)


def _sky_hdr_radiance(d: np.ndarray) -> np.ndarray:
    sun_dir = np.array([0.5, 0.55, 0.67])  # behind the default camera: mirrors show it
    sun_dir /= np.linalg.norm(sun_dir)
    cos_sun = d @ sun_dir
    # A disc of about 1.5 degrees radius at 10^4 times the zenith sky.
    sun = (cos_sun > np.cos(np.radians(1.5)))[..., None] * 1.0e4 * ZENITH.mean()
    return _sky_radiance(d) + sun


def _suns_radiance(d: np.ndarray) -> np.ndarray:
    out = _sky_radiance(d).copy()
    for direction, radius, scale in SUNS:
        axis = np.asarray(direction) / np.linalg.norm(direction)
        disc = (d @ axis > np.cos(np.radians(radius)))[..., None]
        out = out + disc * scale * ZENITH.mean()
    return out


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
    from .. import budget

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


@dataclass(frozen=True)
class Sky:
    """A procedural environment: its name (the scene's ``environment.source``), one line
    for the docs and ``--help``, whether it is HDR (float faces), and its radiance along
    unit directions (linear RGB). A new sky is one record of `SKIES`."""

    name: str
    summary: str
    hdr: bool
    radiance: Callable[[np.ndarray], np.ndarray]


SKIES: dict[str, Sky] = {
    s.name: s
    for s in (
        Sky("sky", "LDR sky: blue gradient, coloured posts on the horizon, checkered ground",
            False, _sky_radiance),
        Sky("sky-hdr", "HDR sky with a small sun 10^4 times brighter than the sky", True,
            _sky_hdr_radiance),
        Sky("axes", "six solid colours, one per face (+X red, -X cyan, +Y green, -Y magenta, "
            "+Z blue, -Z yellow): shows which face a reflection reads", False, _axes_radiance),
        Sky("checker", "a sharp latitude-longitude checkerboard of 24 x 12 cells: every blur "
            "shows", False, _checker_radiance),
        Sky("suns", "the sky with three small bright sources of different sizes and brightness "
            "(radius 0.5, 1.5 and 4 degrees; 10^5, 10^4 and 10^3 times the sky)", True,
            _suns_radiance),
        Sky("studio", "an HDR photo studio: a dim grey room, three large softboxes (key, fill "
            "and a rim strip, 10^2 to 10^3 times the walls) and one bare bulb (10^5): bright "
            "areas of thousands of texels beside a small source", True, _studio_radiance),
        Sky("room", "a room 8 x 4 x 8 m seen from (0, 1, 0): tiled floor, a window, a door, a "
            "ceiling light, a 1 m grid on the walls; a local environment (ROOM_BOX: use it "
            "with environment.box_min, box_max and capture, assets/scenes/room.toml)", False,
            _room_radiance),
    )
}  # fmt: skip


# The registry's names with their lines, and the HDR ones (for the scene's help and checks).
PROCEDURAL = {name: sky.summary for name, sky in SKIES.items()}


HDR_PROCEDURAL = tuple(name for name, sky in SKIES.items() if sky.hdr)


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
    from ..progress import progress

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
