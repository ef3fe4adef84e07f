"""The lecture's rough surface: the sharp reflection and a blurred level blended by
roughness, ``Kr * (texture * (1 - roughness) + textureLod(.., lod) * roughness)``. Its
truth: rough GGX of that roughness (what the blend approximates)."""

from __future__ import annotations

from ..schema import Spec
from .base import Field, MaterialModel, Reach, implicit_levels, lod_levels, rough_truth

FIELDS = (
    Field(
        "roughness",
        0.0,
        Spec(
            "number",
            "blend weight (blend); GGX roughness (mc, prefiltered)",
            lo=0,
            hi=1,
            flag="--roughness",
        ),
    ),
)


def _levels(m, curved: bool, full: int) -> Reach:
    # blend reads texture() too, with its implicit level of detail.
    return implicit_levels(m, curved, full) if curved else lod_levels(m, curved, full)


MODEL = MaterialModel(
    "blend",
    2,
    _levels,
    "Kr * (texture * (1 - roughness) + textureLod(.., lod) * roughness)",
    rough_truth,
    footprint=True,
    gl=True,
    fields=("lod", "roughness"),
    gathers=True,
    glsl="blend.glsl",
)
