"""The GGX lobe by per-pixel importance sampling (``Kr * GGX lobe``): ``samples`` directions
a pixel, each read at level 0, or at its filtered-importance-sampling level (Krivanek and
Colbert 2008). Its truth: rough GGX of the same roughness."""

from __future__ import annotations

from ..schema import Spec
from .base import Field, MaterialModel, Reach, chain_levels, rough_truth

MAX_MC_SAMPLES = 4096

FIELDS = (
    Field(
        "samples",
        64,
        Spec(
            "integer",
            "GGX importance samples per pixel (mc)",
            lo=1,
            hi=MAX_MC_SAMPLES,
            flag="--mc-samples",
        ),
    ),
    Field(
        "filtered",
        True,
        Spec("bool", "read each mc sample at its filtered-importance-sampling level", flag="--fis"),
    ),
)


def _levels(m, curved: bool, full: int) -> Reach:
    return chain_levels(m, curved, full) if m.filtered else Reach(1, None)


def _constants(m) -> dict[str, int]:
    return {"samples": m.samples, "filtered": int(m.filtered)}


MODEL = MaterialModel(
    "mc",
    3,
    _levels,
    "Kr * GGX lobe by per-pixel importance sampling",
    rough_truth,
    fields=("roughness", "samples", "filtered"),
    constants=_constants,
    # an mc sample (importance sampling, its level, the lookup) costs about two
    # prefilter samples: bands of half the rows keep a band near 0.5 s on lavapipe
    work=lambda m: 2 * m.samples,
    gathers=True,
    glsl="mc.glsl",
)
