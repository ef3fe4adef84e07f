"""The lecture's reflective materials and named metal colours for ``Kr``.

``Kr`` presets are normal-incidence reflectances (F0) in linear RGB from
N. Hoffman, "Physics and Math of Shading", SIGGRAPH 2015 course *Physically Based Shading
in Theory and Practice*, the table also printed as Table 9.2 of *Real-Time Rendering*,
4th ed. (Akenine-Möller et al., 2018). ``mirror`` is the ideal reflector of the lecture.
"""

from __future__ import annotations

from dataclasses import dataclass

KR_PRESETS: dict[str, tuple[float, float, float]] = {
    "mirror": (1.0, 1.0, 1.0),
    "gold": (1.000, 0.782, 0.344),
    "silver": (0.972, 0.960, 0.915),
    "copper": (0.955, 0.638, 0.538),
    "aluminium": (0.913, 0.922, 0.924),
    "chrome": (0.549, 0.556, 0.554),
    "iron": (0.562, 0.565, 0.578),
    "titanium": (0.542, 0.497, 0.449),
    "nickel": (0.660, 0.609, 0.526),
    "platinum": (0.673, 0.637, 0.585),
    "brass": (0.910, 0.778, 0.423),
    "zinc": (0.664, 0.824, 0.850),
}

# In the order of the shader's MATERIAL specialization constant: the lecture's three
# models, then the alternatives measured against the ground truth (docs/accuracy.md), then
# the diagnostic that writes the reflected direction.
MODELS = ("mirror", "lod", "blend", "mc", "prefiltered", "direction")
MAX_MC_SAMPLES = 4096

# The lecture reads its blurred level at textureLod(.., 7).
DEFAULT_BLUR_LOD = 7.0


@dataclass(frozen=True)
class Material:
    """One object's reflection model.

    model : ``mirror`` is ``texture(env, r)``; ``lod`` is ``textureLod(env, r, lod)``;
        ``blend`` is ``texture * (1 - roughness) + textureLod(.., lod) * roughness``.
    kr : linear RGB reflectance multiplying the result.
    lod : the blurred mip level read by ``lod`` and ``blend`` (clamped to the chain).
    roughness : blend weight of the blurred level (``blend``), the GGX roughness (``mc``,
        ``prefiltered``; alpha = roughness^2), in [0, 1].
    samples : GGX importance samples per pixel of ``mc``.
    filtered : ``mc`` reads each sample at its filtered-importance-sampling mip level
        (Krivanek and Colbert 2008) instead of level 0.
    """

    model: str = "mirror"
    kr: tuple[float, float, float] = KR_PRESETS["mirror"]
    lod: float = DEFAULT_BLUR_LOD
    roughness: float = 0.0
    samples: int = 64
    filtered: bool = True

    @property
    def model_index(self) -> int:
        return MODELS.index(self.model)
