"""Bright sources evaluated per pixel: the layout of the light list reflect.frag reads.

With ``environment.prefilter = "sun"``, the texels far brighter than the sky are split off
(`vkenv.ggx.split_sun`); the prefiltered map holds only the smooth remainder, and every
pixel adds each bright texel with the GGX lobe of its own roughness:

    sum_k  E_k omega_k D_k(h_k) (R.l_k) / W(alpha_k),    alpha_k^2 = alpha^2 + (r_k / 2)^2,

E_k the texel's excess radiance, omega_k its solid angle, l_k its direction, h_k halfway
between R and l_k, and W the lobe's integral. A texel is a small disc of angular radius
r_k = sqrt(omega_k / pi), not a point: half of it in half-vector angle is added to the
lobe's width in quadrature, so a narrow lobe (a near-mirror) sees a texel-sized disc rather
than an aliased point, and a wide lobe sees the exact point sum.

Texels close together form clusters (a sun is one or a few): once the lobe is
`CLUSTER_RATIO` times wider than a cluster's radius, the cluster counts as one light at its
energy-weighted centre, with its radius as the disc (at roughness 0.5 the small sun is one
light instead of 130 texels; a narrower lobe still sees every texel).

The buffer (std430, set 0 binding 3 of the frame set; shaders/glsl/lights.glsl):
    uint count, uint clusters, 2 x uint padding
    float normaliser[NORMALISER_STEPS]   W(alpha) at alpha = i / (NORMALISER_STEPS - 1)
    vec4 light[2 count]                  (direction xyz, (r / 2)^2), (excess rgb, omega),
                                         sorted by cluster
    vec4 cluster[3 clusters]             (direction, (r / 2)^2), (excess x omega rgb, r),
                                         (first texel, texels, 0, 0)
"""

from __future__ import annotations

import functools

import numpy as np

NORMALISER_STEPS = 256
HEADER_BYTES = 16 + 4 * NORMALISER_STEPS
LIGHT_BYTES = 32
CLUSTER_BYTES = 48
# Mirrors lights.glsl: a cluster is one light once the lobe is this many times wider.
CLUSTER_RATIO = 4.0
# Texels join a cluster within this many of their own widths of its first texel; at most
# MAX_CLUSTERS clusters are made, else (scattered bright texels) none.
CLUSTER_JOIN = 6.0
MAX_CLUSTERS = 64
# The most bright texels kept (vkenv/ggx.py split_sun's limit): 2 MiB of light rows.
MAX_LIGHTS = 65536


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
    if len(sun) == 0 or len(sun) > 16384:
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
    """W(alpha) for alpha = 0, 1/255, ..., 1 (float32); W(0) = 4, its limit."""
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
    rows[:, 3] = (texel_r / 2) ** 2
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
        table.append([*centre, (radius / 2) ** 2, *energy.sum(axis=0), radius, first, len(g), 0, 0])
        first += len(g)
    header = np.array([len(rows), len(table), 0, 0], np.uint32).tobytes()
    body = rows.astype(np.float32).tobytes() if len(rows) else np.zeros(8, np.float32).tobytes()
    extra = np.asarray(table, np.float32).tobytes()
    return header + normaliser_table().tobytes() + body + extra
