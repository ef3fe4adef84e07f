"""Bright sources evaluated per pixel: the layout of the light list reflect.frag reads.

With ``environment.prefilter = "sun"``, the texels far brighter than the sky are split off
(`vkenv.ggx.split_sun`); the prefiltered map holds only the smooth remainder, and every
pixel adds the bright texels' part of the lobe integral at its own roughness. The ground
truth reads the cube bilinearly, so the bright part is the lobe integrated over the
bilinear field sum_k E_k T_k(l): E_k a texel's excess radiance and T_k its bilinear tent
(half-width one texel on its cube face, integral omega_k). lights.glsl evaluates

    sum_k  E_k integral T_k(l) p(l) dl,     p(l) = D(h) (R.l) / W(alpha),

h halfway between R and l, W the lobe's integral. Far from R a tent is its centre with a
second-order correction (p + var / 2 laplacian p, var = omega / 6 per axis); within a few
texels, a 3 x 3 quadrature over the tent on its face (moments exact to the fifth). A lobe
narrower than a texel would alias on any per-texel rule, so there the integral is split by
a partition of unity in the angle from R: beyond about three texels the texels as above,
within them rings of bilinear lookups of the bright field (the environment less the smooth
remainder), which become the bilinear lookup at R as the lobe narrows to a mirror.

Texels close together form clusters (a sun is one or a few): a cluster wholly outside the
near part counts as one light at its energy-weighted centre once the lobe's width and its
distance together exceed `CLUSTER_RATIO` times its radius (its energy's spread as the
variance), so a pixel far from every sun sums a handful of lights, not every texel.

The buffer (std430, set 0 binding 3 of the frame set; shaders/glsl/lights.glsl):
    uint count, uint clusters, 2 x uint padding
    float normaliser[NORMALISER_STEPS]   W(alpha) at alpha = i / (NORMALISER_STEPS - 1)
    vec4 light[2 count]                  (direction xyz, var), (excess rgb, omega),
                                         sorted by cluster; var = omega / 6
    vec4 cluster[3 clusters]             (direction, var), (excess x omega rgb, r),
                                         (first texel, texels, 0, 0); var the
                                         energy's per-axis spread, footprints included
"""

from __future__ import annotations

import functools

import numpy as np

from .ggx import SPLIT_SOURCES, SPLIT_TEXELS

NORMALISER_STEPS = 256
HEADER_BYTES = 16 + 4 * NORMALISER_STEPS
LIGHT_BYTES = 32
CLUSTER_BYTES = 48
# Mirrors lights.glsl: a cluster far enough from R (lobe width and distance together, in
# its radii) is one light.
CLUSTER_RATIO = 4.0
# Texels join a cluster within this many of their own widths of its first texel; at most
# MAX_CLUSTERS clusters are made, else (scattered bright texels) none.
CLUSTER_JOIN = 6.0
# The most clusters and bright texels: what vkenv/ggx.py split_sun keeps at most (512 KiB
# of light rows).
MAX_CLUSTERS = SPLIT_SOURCES
MAX_LIGHTS = SPLIT_TEXELS


def capacity(face_size: int) -> int:
    """Rows a light list of a cube of ``face_size`` may need: every texel, at most
    `MAX_LIGHTS`."""
    return min(MAX_LIGHTS, 6 * face_size * face_size)


def buffer_bytes(rows: int) -> int:
    """Bytes of a light list holding ``rows`` lights and their clusters (at least the
    header and one row)."""
    clusters = min(MAX_CLUSTERS, rows)
    return HEADER_BYTES + LIGHT_BYTES * max(1, rows) + CLUSTER_BYTES * clusters


def clusters(sun: np.ndarray) -> list[np.ndarray]:
    """Indices of ``sun``'s rows grouped into clusters (brightest first), or [] when they
    would make more than `MAX_CLUSTERS`."""
    if len(sun) == 0 or len(sun) > MAX_LIGHTS:
        return []
    dirs = sun[:, :3].astype(np.float64)
    width = np.sqrt(sun[:, 7].astype(np.float64))  # a texel's angular width
    order = np.argsort(-(sun[:, 4:7] @ np.array([0.2126, 0.7152, 0.0722])) * sun[:, 7])
    seeds: list[int] = []
    members: list[list[int]] = []
    for i in order:
        if seeds:
            cos = dirs[seeds] @ dirs[i]
            j = int(np.argmax(cos))
            if np.arccos(min(1.0, cos[j])) < CLUSTER_JOIN * width[i]:
                members[j].append(int(i))
                continue
        if len(seeds) == MAX_CLUSTERS:
            return []
        seeds.append(int(i))
        members.append([int(i)])
    return [np.asarray(m) for m in members]


@functools.cache
def normaliser_table() -> np.ndarray:
    """W(alpha) for alpha = 0, 1/255, ..., 1 (float32); W(0) = 4, its limit. Stored
    (`vkenv.tables.LOBE_NORMALISER`: making it took 0.37 s, half a small render's
    process time); a test holds it to `make_normaliser_table` bit for bit."""
    from .tables import LOBE_NORMALISER

    return np.asarray(LOBE_NORMALISER, np.float32)


def make_normaliser_table() -> np.ndarray:
    """`normaliser_table` computed (`vkenv.ggx.lobe_normaliser` at each alpha)."""
    from .ggx import lobe_normaliser

    alphas = np.linspace(0.0, 1.0, NORMALISER_STEPS)
    table = [4.0] + [lobe_normaliser(float(a)) for a in alphas[1:]]
    return np.asarray(table, np.float32)


def pack(sun: np.ndarray) -> bytes:
    """The light list of `split_sun`'s (K, 8) rows (direction, 0, excess rgb, omega)."""
    sun = np.asarray(sun, np.float32).reshape(-1, 8)
    groups = clusters(sun)
    order = np.concatenate(groups) if groups else np.arange(len(sun))
    rows = sun[order].astype(np.float64)
    texel_r = np.sqrt(rows[:, 7] / np.pi)  # the disc of a texel's solid angle
    rows[:, 3] = rows[:, 7] / 6  # per-axis variance of a texel's bilinear footprint
    table = []
    first = 0
    for g in groups:
        part = rows[first : first + len(g)]
        energy = part[:, 4:7] * part[:, 7:8]
        weight = energy @ np.array([0.2126, 0.7152, 0.0722]) + 1e-30
        centre = (part[:, :3] * weight[:, None]).sum(axis=0)
        centre /= np.linalg.norm(centre)
        spread = np.arccos(np.clip(part[:, :3] @ centre, -1.0, 1.0))
        radius = float((spread + texel_r[first : first + len(g)]).max())
        # per-axis variance of the cluster's energy about its centre, footprints included
        variance = float((weight * (spread**2 / 2 + part[:, 3])).sum() / weight.sum())
        table.append([*centre, variance, *energy.sum(axis=0), radius, first, len(g), 0, 0])
        first += len(g)
    header = np.array([len(rows), len(table), 0, 0], np.uint32).tobytes()
    body = rows.astype(np.float32).tobytes() if len(rows) else np.zeros(8, np.float32).tobytes()
    extra = np.asarray(table, np.float32).tobytes()
    return header + normaliser_table().tobytes() + body + extra
