"""The lecture's blurred mirror: ``Kr * textureLod(env, r, lod)``, one fixed level of the
mip chain. Its truth is the mirror it blurs (a fixed blur has no roughness)."""

from __future__ import annotations

from ..schema import Spec
from .base import Field, MaterialModel, lod_levels, mirror_truth

# The lecture reads its blurred level at textureLod(.., 7).
DEFAULT_BLUR_LOD = 7.0

FIELDS = (
    Field(
        "lod",
        DEFAULT_BLUR_LOD,
        Spec("number", "blurred mip level of lod and blend", lo=0, hi=32, flag="--lod"),
    ),
)
MODEL = MaterialModel(
    "lod",
    1,
    lod_levels,
    "Kr * textureLod(env, r, lod)",
    mirror_truth,  # a fixed blur of a mirror: the truth it approximates
    gl=True,
    fields=("lod",),
    gathers=True,
    glsl="lod.glsl",
)
