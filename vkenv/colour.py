"""sRGB transfer functions and tone mapping on linear float arrays.

The GPU path does the same in ``shaders/glsl/tonemap.glsl``; these functions are the CPU
reference and the path for float readbacks written as PNG.
"""

from __future__ import annotations

import numpy as np

TONEMAPS = ("none", "reinhard", "aces")


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 decode of values in [0, 1]; float64 out."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 encode; input clipped to [0, 1]; float64 out."""
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


def tonemap(c: np.ndarray, method: str, exposure: float = 1.0) -> np.ndarray:
    """Exposure then tone mapping of linear RGB; the result is linear in [0, 1].

    ``aces`` is Narkowicz's 2015 fit of the ACES filmic curve; ``reinhard`` is x / (1 + x);
    ``none`` only clips.
    """
    x = np.maximum(np.asarray(c, dtype=np.float64) * exposure, 0.0)
    if method == "none":
        y = x
    elif method == "reinhard":
        y = x / (1.0 + x)
    elif method == "aces":
        y = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)
    else:
        raise ValueError(f"unknown tone map {method!r}; expected one of {', '.join(TONEMAPS)}")
    return np.clip(y, 0.0, 1.0)


def to_srgb8(linear: np.ndarray) -> np.ndarray:
    """Linear [0, 1] values to sRGB-encoded uint8, rounded to nearest."""
    return np.round(linear_to_srgb(linear) * 255.0).astype(np.uint8)
