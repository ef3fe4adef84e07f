"""The host side of the glTF metallic-roughness material (the ``pbr`` model): the
split-sum scale-and-bias table made by vkenv's own GGX code, the environment's irradiance
as order-2 spherical harmonics, and a float64 CPU reference of the whole shading that
the shader (shaders/glsl/pbr.glsl) is held to.

The model (docs/pbr.md): specular = prefiltered radiance x (F0 A + B), with A, B the
split-sum table of the GGX lobe (Smith masking, alpha = roughness^2) and F0 the base
colour for a metal, 0.04 for a dielectric; multiple scattering added as Fdez-Agüera's
(2019) energy compensation; diffuse = the dielectric's base colour x the irradiance over
pi x what the specular leaves. A metallic value between 0 and 1 mixes the metal's and the
dielectric's result, as glTF 2.0's BRDF does, so a white furnace stays white at every
roughness and metalness.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .ggx import smith_g1

DIELECTRIC_F0 = 0.04  # glTF's dielectric: ior 1.5
TABLE_SIZE = 32
TABLE_SAMPLES = 1024
MIN_ALPHA = 1e-4  # the shader's floor on alpha = roughness^2 (ggx.glsl's)


def _hammersley(n: int) -> np.ndarray:
    i = np.arange(n, dtype=np.uint64)
    bits = i.copy()
    bits = ((bits << np.uint64(16)) | (bits >> np.uint64(16))) & np.uint64(0xFFFFFFFF)
    for shift, mask in ((1, 0x55555555), (2, 0x33333333), (4, 0x0F0F0F0F), (8, 0x00FF00FF)):
        m = np.uint64(mask)
        bits = ((bits & m) << np.uint64(shift)) | ((bits >> np.uint64(shift)) & m)
    return np.stack([(i.astype(np.float64) + 0.5) / n, bits.astype(np.float64) / 2**32], 1)


def split_sum(n_dot_v: np.ndarray, roughness: float, samples: int = TABLE_SAMPLES) -> np.ndarray:
    """(len(n_dot_v), 2) the split-sum terms A, B of the GGX BRDF (separable Smith masking,
    F = Schlick's): the BRDF's directional albedo is F0 A + B. By sampling the visible
    normals (Heitz 2018) on a Hammersley set, whose weight is the masking of the reflected
    direction alone (low variance at grazing views): float64."""
    alpha = max(roughness * roughness, MIN_ALPHA)
    nv = np.clip(np.asarray(n_dot_v, np.float64), 1e-4, 1.0)
    u = _hammersley(samples)
    v = np.stack([np.sqrt(1 - nv * nv), np.zeros_like(nv), nv], 1)  # (P, 3), in x-z
    vh = np.stack([alpha * v[:, 0], np.zeros_like(nv), v[:, 2]], 1)
    vh /= np.linalg.norm(vh, axis=1, keepdims=True)
    # the frame of the stretched view: T1 along +y (v lies in x-z), T2 = vh x T1
    t2_axis = np.stack([-vh[:, 2], np.zeros_like(nv), vh[:, 0]], 1)
    r, phi = np.sqrt(u[:, 0]), 2 * np.pi * u[:, 1]
    p1, p2 = r * np.cos(phi), r * np.sin(phi)
    s = 0.5 * (1 + vh[:, 2:3])
    p2 = (1 - s) * np.sqrt(1 - p1 * p1)[None, :] + s * p2[None, :]  # (P, S)
    p1 = np.broadcast_to(p1, p2.shape)
    pz = np.sqrt(np.maximum(0.0, 1 - p1 * p1 - p2 * p2))
    nh = p1[..., None] * np.array([0.0, 1.0, 0.0]) + p2[..., None] * t2_axis[:, None, :]
    nh = nh + pz[..., None] * vh[:, None, :]
    h = np.stack([alpha * nh[..., 0], alpha * nh[..., 1], np.maximum(nh[..., 2], 0.0)], -1)
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    v_h = np.einsum("pk,psk->ps", v, h)
    l_z = 2 * v_h * h[..., 2] - v[:, None, 2]
    weight = np.where(l_z > 0, smith_g1(np.maximum(l_z, 1e-12), alpha), 0.0)
    fc = (1 - np.clip(v_h, 0, 1)) ** 5
    return np.stack([np.mean((1 - fc) * weight, 1), np.mean(fc * weight, 1)], 1)


@lru_cache(maxsize=2)
def split_sum_table(size: int = TABLE_SIZE, samples: int = TABLE_SAMPLES) -> np.ndarray:
    """(size, size, 4) float32: texel (row j, column i) holds A, B (then 0, 0) at
    roughness j / (size - 1) and n.v = (i / (size - 1))^2: samples on the edges, so that
    a mirror and roughness 1 are read exactly, and closer together at grazing views,
    where the terms change fastest. Read it with `table_coordinates`."""
    x = np.arange(size) / (size - 1)
    table = np.zeros((size, size, 4), np.float32)
    for j, r in enumerate(x):
        table[j, :, :2] = split_sum(x * x, float(r), samples)
    table.flags.writeable = False
    return table


def table_coordinates(size: int, n_dot_v: np.ndarray, roughness: np.ndarray) -> np.ndarray:
    """(..., 2) the texture coordinates the shader reads the table at (pbr.glsl's
    split_sum_at): through texel centres, sqrt(n.v) across."""
    x = np.sqrt(np.clip(n_dot_v, 0.0, 1.0))
    return (np.stack(np.broadcast_arrays(x, roughness), -1) * (size - 1) + 0.5) / size


def table_lookup(table: np.ndarray, n_dot_v: np.ndarray, roughness: np.ndarray) -> np.ndarray:
    """Bilinear read of `split_sum_table` as the sampler does it: (..., 2)."""
    size = table.shape[0]
    uv = table_coordinates(size, np.asarray(n_dot_v), np.asarray(roughness))
    x = np.clip(uv[..., 0] * size - 0.5, 0, size - 1)
    y = np.clip(uv[..., 1] * size - 0.5, 0, size - 1)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    x1, y1 = np.minimum(x0 + 1, size - 1), np.minimum(y0 + 1, size - 1)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    t = table[..., :2].astype(np.float64)
    top = t[y0, x0] * (1 - fx) + t[y0, x1] * fx
    bottom = t[y1, x0] * (1 - fx) + t[y1, x1] * fx
    return top * (1 - fy) + bottom * fy


# --- irradiance ----------------------------------------------------------------------
IRRADIANCE_SIZE = 32  # the irradiance cube's faces (the cosine lobe is broad: bilinear
# between 2.8° texels is within 0.1% of the exact sum, tests/test_pbr.py)
SOURCE_BINS = 64  # the environment is summed in at most 64² bins a face


def _binned(faces: np.ndarray, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """The environment's light summed in ``bins``² bins a face: (B, 3) radiance x solid
    angle (exact: every texel counted once) and (B, 3) each bin's mean direction."""
    from .cubemap import one_face_directions
    from .ggx import texel_solid_angles

    n = faces.shape[1]
    m = min(n, bins)
    edges = (np.arange(m) * n) // m  # each bin's first texel
    omega = texel_solid_angles(n)
    energy, dirs = [], []
    for f in range(6):
        w = omega[f][..., None]
        e = np.add.reduceat(np.add.reduceat(w * faces[f, ..., :3], edges, 0), edges, 1)
        d = one_face_directions(f, n) * w
        d = np.add.reduceat(np.add.reduceat(d, edges, 0), edges, 1)
        energy.append(e.reshape(-1, 3))
        dirs.append(d.reshape(-1, 3))
    d = np.concatenate(dirs)
    return np.concatenate(energy), d / np.linalg.norm(d, axis=1, keepdims=True)


def irradiance_at(faces: np.ndarray, normals: np.ndarray, bins: int = SOURCE_BINS,
                  chunk: int = 1024) -> np.ndarray:  # fmt: skip
    """(P, 3) irradiance over pi (the cosine-weighted mean radiance: 1 in a white
    furnace) at unit ``normals`` (P, 3), from the cube's level 0 ``faces`` (6, N, N, >=3)
    linear radiance summed in ``bins``² bins a face."""
    energy, dirs = _binned(np.asarray(faces, np.float64), bins)
    # the products in float32 (three times faster; a sum of 24 576 positive terms keeps
    # 1e-5 of its value), the bins and the result in float64
    energy32, dirs32 = (energy / np.pi).astype(np.float32), dirs.astype(np.float32)
    n32 = np.asarray(normals, np.float32)
    out = np.empty((len(normals), 3))
    for lo in range(0, len(normals), chunk):
        out[lo : lo + chunk] = np.maximum(n32[lo : lo + chunk] @ dirs32.T, 0.0) @ energy32
    return out


def irradiance_cube(faces: np.ndarray, size: int = IRRADIANCE_SIZE) -> np.ndarray:
    """(6, size, size, 4) float32: the irradiance over pi at each texel's direction (the
    cube the shader reads at the normal), alpha 1."""
    from .cubemap import face_texel_directions

    d = face_texel_directions(size).reshape(-1, 3)
    out = np.ones((6 * size * size, 4), np.float32)
    out[:, :3] = irradiance_at(faces, d)
    return out.reshape(6, size, size, 4)


# --- the shading, on the CPU --------------------------------------------------------
def _lobe(f0: np.ndarray, ab: np.ndarray, multiscatter: bool) -> tuple[np.ndarray, np.ndarray]:
    """Single-scattering F_ss E_ss and the multiple-scattering F_ms E_ms (0 without
    ``multiscatter``) of a GGX lobe of normal reflectance ``f0`` (..., 3) from the
    table's A, B (..., 2)."""
    a, b = ab[..., :1], ab[..., 1:2]
    ess = a + b
    fss_ess = f0 * a + b
    ems = 1.0 - ess
    f_avg = f0 + (1.0 - f0) / 21.0
    fms_ems = ems * fss_ess * f_avg / (1.0 - ems * f_avg)
    return fss_ess, fms_ems * float(multiscatter)


def shade(
    base_colour: np.ndarray,
    metallic: np.ndarray,
    ab: np.ndarray,
    radiance: np.ndarray,
    irradiance: np.ndarray,
    multiscatter: bool = True,
) -> np.ndarray:
    """(..., 3) light reflected by the pbr model: ``radiance`` the prefiltered lobe's
    (..., 3), ``irradiance`` over pi (..., 3), ``ab`` the table's terms at the pixel's n.v
    and roughness; the metal's and the dielectric's results mixed by ``metallic``."""
    base = np.asarray(base_colour, np.float64)
    m = np.asarray(metallic, np.float64)[..., None] if np.ndim(metallic) else float(metallic)
    ss_m, ms_m = _lobe(base, ab, multiscatter)
    metal = ss_m * radiance + ms_m * irradiance
    ss_d, ms_d = _lobe(np.full_like(base, DIELECTRIC_F0), ab, multiscatter)
    dielectric = ss_d * radiance + (ms_d + base * (1.0 - ss_d - ms_d)) * irradiance
    return metal * m + dielectric * (1 - m)
