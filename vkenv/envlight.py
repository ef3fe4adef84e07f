"""Importance sampling of the environment's light for traced paths: the table
shaders/glsl/env_sampling.glsl draws directions from, built on the host from a level of
the environment's cube as the device holds it.

A texel of the table is drawn with probability P_k proportional to its luminance times
its solid angle, then a point uniform in the texel's square on its cube face, so the
density of direction w in texel k is

    pdf(w) = P_k * S^2 / 4 * |q|^3,

S the table's face size and q the point on the unit cube's face that w goes through
(dw = dA / |q|^3, a face spans 2 x 2). The luminance is the texel's blurred by the tent
that bilinear filtering gives it ([1, 6, 1] / 8 on each axis: the share of a texel's
bilinear footprint that falls on it and on its neighbours), so a direction just beside a
bright texel, which a lookup sees a part of that texel in, is drawn as often as it is
lit. The table's face is the first level of the cube at most `TABLE_FACE` wide.

Drawing: a cumulative table (float32, its last entry exactly 1) and a guide table of as
many entries (Chen and Asau's cut points: entry j is the first texel whose cumulative
share exceeds j / n), so a draw reads the guide at floor(u n) and steps on, on average
one step. Layout of the storage buffer (std430, set 1 binding `BINDING` of a traced
pipeline), 32-bit words:

    uint size (S), uint count (6 S^2, or 0 where the environment is black), 2 x padding
    float cdf[count]   the share of texels 0..k (face, row, column order)
    uint guide[count]
"""

from __future__ import annotations

import numpy as np

from .colour import srgb_to_linear
from .formats import fmt, level_size
from .ggx import texel_solid_angles

# The widest face the table is made at: 6 x 256^2 texels, 3 MiB.
TABLE_FACE = 256
HEADER_WORDS = 4
# Rec. 709 luminance of linear RGB.
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
# The bilinear footprint of a texel as the shares of its cell and its neighbours' (1-D).
TENT = np.array([1.0, 6.0, 1.0]) / 8.0


def table_level(cube_size: int) -> int:
    """The level of a cube of ``cube_size`` the table is made from: the first at most
    `TABLE_FACE` wide."""
    level = 0
    while level_size(cube_size, level) > TABLE_FACE:
        level += 1
    return level


def table_bytes(face: int) -> int:
    """Bytes of the table for faces of ``face`` texels."""
    return 4 * (HEADER_WORDS + 2 * 6 * face * face)


def luminance_of(level: np.ndarray, format_name: str) -> np.ndarray:
    """Linear luminance (6, n, n) of a cube level as `vkenv.gpu.cube.CubeMap.read_level`
    returns it (stored values: 8-bit sRGB decoded, as a lookup decodes them)."""
    f = fmt(format_name)
    rgb = np.asarray(level[..., :3], np.float64)
    if not f.float:
        rgb = rgb / 255.0
        if f.srgb:
            rgb = srgb_to_linear(rgb)
    lum = rgb @ LUMINANCE
    return np.where(np.isfinite(lum) & (lum > 0.0), lum, 0.0)


def _blurred(lum: np.ndarray) -> np.ndarray:
    """Each face blurred by `TENT` on both axes (edges repeated: across a face's edge the
    seamless lookup's share goes to the other face, which only costs some noise there)."""
    p = np.pad(lum, ((0, 0), (1, 1), (1, 1)), mode="edge")
    rows = TENT[0] * p[:, :-2] + TENT[1] * p[:, 1:-1] + TENT[2] * p[:, 2:]
    return TENT[0] * rows[:, :, :-2] + TENT[1] * rows[:, :, 1:-1] + TENT[2] * rows[:, :, 2:]


def build_table(lum: np.ndarray) -> np.ndarray:
    """The buffer's words (uint32) for the cube luminance ``lum`` (6, S, S)."""
    faces, size, width = lum.shape
    if faces != 6 or size != width:
        raise ValueError(f"a cube's luminance is (6, S, S), got {lum.shape}")
    weight = (_blurred(lum) * texel_solid_angles(size)).reshape(-1)
    total = float(weight.sum())
    n = weight.size
    if not (total > 0.0 and np.isfinite(total)):
        return np.array([size, 0, 0, 0], np.uint32)  # black: nothing to draw
    cdf = (np.cumsum(weight) / total).astype(np.float32)
    cdf[-1] = 1.0
    # guide j: the first texel whose cumulative share exceeds j / n (as the shader's
    # float32 comparisons see both)
    cuts = (np.arange(n, dtype=np.float64) / n).astype(np.float32)
    guide = np.minimum(np.searchsorted(cdf, cuts, side="right"), n - 1).astype(np.uint32)
    out = np.empty(HEADER_WORDS + 2 * n, np.uint32)
    out[:HEADER_WORDS] = (size, n, 0, 0)
    out[HEADER_WORDS : HEADER_WORDS + n] = cdf.view(np.uint32)
    out[HEADER_WORDS + n :] = guide
    return out


def table_of_level(level: np.ndarray, format_name: str) -> np.ndarray:
    """The buffer's words for a cube level read back (`luminance_of`)."""
    return build_table(luminance_of(level, format_name))


def texel_shares(words: np.ndarray) -> np.ndarray:
    """P_k of every texel of a table (the shader's difference of consecutive entries)."""
    n = int(words[1])
    cdf = words[HEADER_WORDS : HEADER_WORDS + n].view(np.float32).astype(np.float64)
    return np.diff(cdf, prepend=0.0)


def draw(words: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The texels the shader draws for uniform ``u`` (its guide walk, on the host)."""
    n = int(words[1])
    cdf = words[HEADER_WORDS : HEADER_WORDS + n].view(np.float32)
    guide = words[HEADER_WORDS + n : HEADER_WORDS + 2 * n]
    u = np.minimum(np.asarray(u, np.float32), np.float32(0.99999994))
    i = guide[np.minimum((u * np.float32(n)).astype(np.int64), n - 1)].astype(np.int64)
    while True:  # back where the guide overshot, on where it stopped short
        back = (i > 0) & (cdf[np.maximum(i - 1, 0)] > u)
        on = ~back & (i < n - 1) & (cdf[i] <= u)
        if not (back.any() or on.any()):
            return i
        i = i - back + on
