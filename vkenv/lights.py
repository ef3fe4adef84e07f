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

The buffer (std430, set 0 binding 3 of the frame set; shaders/glsl/lights.glsl):
    uint count, 3 x uint padding
    float normaliser[NORMALISER_STEPS]   W(alpha) at alpha = i / (NORMALISER_STEPS - 1)
    vec4 light[2 count]                  (direction xyz, (r / 2)^2), (excess rgb, omega)
"""

from __future__ import annotations

import functools

import numpy as np

NORMALISER_STEPS = 256
HEADER_BYTES = 16 + 4 * NORMALISER_STEPS
LIGHT_BYTES = 32
# The most bright texels kept (vkenv/ggx.py split_sun's limit): 2 MiB of light rows.
MAX_LIGHTS = 65536


def capacity(face_size: int) -> int:
    """Rows a light list of a cube of ``face_size`` may need: every texel, at most
    `MAX_LIGHTS`."""
    return min(MAX_LIGHTS, 6 * face_size * face_size)


def buffer_bytes(rows: int) -> int:
    """Bytes of a light list holding ``rows`` lights (at least the header and one row)."""
    return HEADER_BYTES + LIGHT_BYTES * max(1, rows)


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
    rows = sun.copy()
    rows[:, 3] = sun[:, 7] / np.pi / 4.0  # (r / 2)^2 with r = sqrt(omega / pi)
    header = np.array([len(rows), 0, 0, 0], np.uint32).tobytes()
    body = rows.tobytes() if len(rows) else np.zeros(8, np.float32).tobytes()
    return header + normaliser_table().tobytes() + body
