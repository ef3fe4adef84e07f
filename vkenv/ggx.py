"""The GGX reflection lobe and its float64 CPU integrator (the CPU ground truth).

The lobe of roughness rho (alpha = rho^2) around a direction R, under the split-sum
assumption n = v = R of Karis 2013, weighs incoming light by D(h) (R.l):

    L_ref(R) = integral of L(l) D(h) (R.l) dl / integral of D(h) (R.l) dl,
    over the hemisphere R.l > 0, with h = (R + l) / |R + l|,

and D the Trowbridge-Reitz (GGX) distribution D(h) = alpha^2 / (pi ((R.h)^2 (alpha^2 - 1) + 1)^2).
Here the integral is a quadrature over the texels of a fine cube grid, each weighted by its
exact solid angle, with L read by the same seamless bilinear lookup as the GPU.
"""

from __future__ import annotations

import numpy as np

from .cubemap import face_texel_directions, sample_cube_bilinear


def ggx_d(cos_h: np.ndarray, alpha: float) -> np.ndarray:
    a2 = alpha * alpha
    d = cos_h * cos_h * (a2 - 1.0) + 1.0
    return a2 / (np.pi * d * d)


def texel_solid_angles(size: int) -> np.ndarray:
    """Exact solid angle of every texel of a cube of ``size``: (6, size, size) float64,
    summing to 4 pi."""
    edges = np.linspace(-1.0, 1.0, size + 1)

    def f(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.arctan2(u * v, np.sqrt(u * u + v * v + 1.0))

    v, u = np.meshgrid(edges, edges, indexing="ij")
    corner = f(u, v)
    face = corner[1:, 1:] - corner[:-1, 1:] - corner[1:, :-1] + corner[:-1, :-1]
    return np.broadcast_to(face, (6, size, size)).copy()


def lobe_cpu(
    faces: np.ndarray,
    directions: np.ndarray,
    roughness: float,
    grid: int | None = None,
    chunk: int = 64,
) -> np.ndarray:
    """The GGX lobe integral around each direction, by quadrature, in float64.

    Parameters
    ----------
    faces : (6, N, N, C) linear radiance of the environment's level 0.
    directions : (P, 3) lobe axes (need not be unit length).
    roughness : GGX roughness; 0 is the mirror lookup.
    grid : face size of the quadrature grid (default 2 N); it must resolve the lobe,
        whose width is about alpha radians: grid >> 2 / alpha.

    Returns
    -------
    (P, C) float64.
    """
    faces = np.asarray(faces, np.float64)
    d = np.asarray(directions, np.float64).reshape(-1, 3)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    if roughness == 0:
        return sample_cube_bilinear(faces, d)
    grid = grid or 2 * faces.shape[1]
    alpha = roughness * roughness
    l_dirs = face_texel_directions(grid).reshape(-1, 3)
    omega = texel_solid_angles(grid).reshape(-1)
    radiance = sample_cube_bilinear(faces, l_dirs)
    out = np.empty((len(d), faces.shape[3]))
    for start in range(0, len(d), chunk):
        c = d[start : start + chunk] @ l_dirs.T  # R.l
        cos_h = np.sqrt(np.clip((1.0 + c) * 0.5, 0.0, 1.0))  # R.h for h = (R + l) / |R + l|
        w = np.where(c > 0, ggx_d(cos_h, alpha) * c, 0.0) * omega
        out[start : start + chunk] = (w @ radiance) / w.sum(axis=1, keepdims=True)
    return out
