"""Per-pixel data (AOVs) from the diagnostic passes: which pass gives each, and how its
raw float picture is turned into the values (`vkenv.Renderer.aovs`)."""

from __future__ import annotations

import numpy as np

from .errors import SceneError

# The per-pixel data `Renderer.aovs` gives (and `vkenv render --aov`).
AOVS = ("alpha", "depth", "normal", "object", "direction")
# The diagnostic model (`vkenv.passes.AovPass`) each is drawn with: depth's red holds the
# view-space depth, its green the object's number + 1; every model writes alpha 1.
_MODEL = {"alpha": "depth", "depth": "depth", "object": "depth"}
_MODEL.update(normal="normal", direction="direction")


def aov_models(names: tuple[str, ...]) -> list[str]:
    """The diagnostic models ``names`` need, each once, or a SceneError naming the unknown."""
    bad = [n for n in names if n not in AOVS]
    if bad:
        raise SceneError(f"unknown AOV {', '.join(bad)}; known: {', '.join(AOVS)}")
    return list(dict.fromkeys(_MODEL[n] for n in names))


def decode_aovs(raw: dict[str, np.ndarray], names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The AOVs ``names`` from the float64 pictures of their models: coverage is any
    pass's alpha; a silhouette's resolved means are divided by it."""
    cover = next(iter(raw.values()))[..., 3]
    inside = cover >= 0.5
    safe = np.where(cover > 0, cover, 1.0)
    out: dict[str, np.ndarray] = {}
    for n in names:
        if n == "alpha":
            out[n] = cover
        elif n == "depth":
            out[n] = np.where(inside, raw["depth"][..., 0] / safe, np.inf)
        elif n == "object":
            out[n] = np.where(inside, np.rint(raw["depth"][..., 1] / safe) - 1, -1)
        else:
            v = raw[n][..., :3]
            length = np.linalg.norm(v, axis=-1, keepdims=True)
            out[n] = np.where(inside[..., None], v / np.where(length > 0, length, 1), 0.0)
    return {k: v.astype(np.float32) for k, v in out.items()}
