"""The glTF metallic-roughness material as Mitsuba 3's ``principled`` BSDF: the truth the
pbr model is measured against (docs/pbr.md writes the mapping down).

base colour -> base_color (the texture decoded from sRGB, times the factor); metallic and
roughness -> metallic and roughness (the texture's blue and green channels times the
factors; Mitsuba's alpha is roughness², as glTF's); a dielectric's ior 1.5 -> specular 0.5
(Mitsuba's default, F0 = 0.04); no specular tint, sheen, clearcoat or transmission; the
normal map -> a ``normalmap`` wrapper (its scale baked into its texels). Occlusion is not
mapped: the path tracer traces the occlusion of the geometry itself (detail baked into a
map, as the shipped tiles' grooves, is missing from the truth). Mitsuba's BSDFs scatter
once between microfacets (no multiple-scattering energy) and its diffuse is Disney's,
with a retro-reflection at grazing angles, not glTF's Lambert: both differences are in the
errors quoted against it.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _bitmap(texels: np.ndarray) -> dict:
    import mitsuba as mi

    return {
        "type": "bitmap",
        "bitmap": mi.Bitmap(np.ascontiguousarray(texels, np.float32)),
        "raw": True,  # already linear
        "filter_type": "bilinear",
        "wrap_mode": "repeat",
    }


def principled_bsdf(material: Any, mesh: Any = None) -> dict:
    """The principled BSDF of ``material`` (a pbr `vkenv.materials.Material`), reading the
    textures of ``mesh`` (a glTF part) where the material reads its maps."""
    from .colour import srgb_to_linear

    surface = mesh.surface if mesh is not None and material.maps else None
    maps = surface.maps() if surface is not None else {}
    base: Any = {"type": "rgb", "value": [float(c) for c in material.base_colour]}
    metallic: Any = float(material.metallic)
    roughness: Any = float(material.roughness)
    if "base_colour" in maps:
        rgb = srgb_to_linear(maps["base_colour"].texels[..., :3] / 255.0)
        base = _bitmap(rgb * np.asarray(material.base_colour))
    if "metallic_roughness" in maps:
        mr = maps["metallic_roughness"].texels / 255.0
        metallic = _bitmap(mr[..., 2:3] * material.metallic)
        roughness = _bitmap(mr[..., 1:2] * material.roughness)
    bsdf = {
        "type": "principled",
        "base_color": base,
        "metallic": metallic,
        "roughness": roughness,
        "specular": 0.5,
        "spec_tint": 0.0,
    }
    if "normal" in maps:
        n = maps["normal"].texels[..., :3] / 255.0 * 2 - 1
        n[..., :2] *= surface.normal_scale
        n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
        bsdf = {"type": "normalmap", "normalmap": _bitmap((n + 1) / 2), "bsdf": bsdf}
    return bsdf
