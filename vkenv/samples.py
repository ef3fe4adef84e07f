"""The points of a pixel traced paths start from, and the 2D draws of their bounces
(shaders/glsl/samples.glsl), on the host:
the same 32-bit operations, so tests can check the shader's sequence by its properties
(stratified prefixes, independent axes, no repeated point) without reading the GPU."""

from __future__ import annotations

import numpy as np

M32 = 0xFFFFFFFF


def _rev(x: np.ndarray) -> np.ndarray:
    x = x.astype(np.uint64) & M32
    out = np.zeros_like(x)
    for _ in range(32):
        out = (out << np.uint64(1)) | (x & np.uint64(1))
        x >>= np.uint64(1)
    return out & M32


def _mul(a: np.ndarray, b: int) -> np.ndarray:
    return (a.astype(np.uint64) * np.uint64(b)) & M32


def lk_permute(x: np.ndarray, seed: np.ndarray) -> np.ndarray:
    x = (x.astype(np.uint64) + seed.astype(np.uint64)) & M32
    for k in (0x6C50B47C, 0xB82F1E52, 0xC7AFE638, 0x8D22F6E6):
        x ^= _mul(x, k)
    return x


def owen_scramble(x: np.ndarray, seed: np.ndarray) -> np.ndarray:
    return _rev(lk_permute(_rev(x), seed))


def sobol_second(i: np.ndarray) -> np.ndarray:
    i = i.astype(np.uint64) & M32
    v = np.full_like(i, 0x80000000)
    r = np.zeros_like(i)
    for _ in range(32):
        r ^= np.where(i & np.uint64(1), v, np.uint64(0))
        v ^= v >> np.uint64(1)
        i >>= np.uint64(1)
    return r


def seed_hash(x: np.ndarray) -> np.ndarray:
    x = x.astype(np.uint64) & M32
    x ^= x >> np.uint64(16)
    x = _mul(x, 0x7FEB352D)
    x ^= x >> np.uint64(15)
    x = _mul(x, 0x846CA68B)
    x ^= x >> np.uint64(16)
    return x


def sobol_pairs(key: tuple[int, int], index: np.ndarray, dim: int = 0) -> np.ndarray:
    """Points ``index`` of 2D pattern ``dim`` of the pixel keyed ``key`` (its window
    coordinates), (N, 2) in [0, 1): pattern 0 is where the paths start, 1 + 2b and 2 + 2b
    bounce b's lobe and light draws."""
    kx, ky = (np.uint64(k) for k in key)
    seed = seed_hash(_mul(np.array([kx]), 0x9E3779B9) ^ seed_hash(np.array([ky + 0x632BE5AB])))
    if dim:
        seed = seed_hash(seed ^ seed_hash((_mul(np.array([dim]), 0x68E31DA4) + 0x1B56C4E9) & M32))
    i = owen_scramble(np.asarray(index, np.uint64), np.broadcast_to(seed, np.shape(index)))
    x = owen_scramble(_rev(i), seed_hash(seed + 1))
    y = owen_scramble(sobol_second(i), seed_hash(seed + 2))
    return np.stack([x >> np.uint64(8), y >> np.uint64(8)], -1).astype(np.float64) / 16777216.0


def pixel_points(key: tuple[int, int], index: np.ndarray) -> np.ndarray:
    """Points ``index`` of the pixel keyed ``key`` (where its paths start), (N, 2) in
    [0, 1): `sobol_pairs`' pattern 0."""
    return sobol_pairs(key, index, 0)
