"""The lecture's mirror: ``Kr * texture(env, r)``, the environment read in the reflected
direction at the pixel's own footprint (the implicit level of detail). Its truth: a
perfect mirror (a smooth conductor, Fresnel 1, reflectance Kr)."""

from __future__ import annotations

from .base import MaterialModel, implicit_levels, mirror_truth

FIELDS = ()
MODEL = MaterialModel(
    "mirror",
    0,
    implicit_levels,
    "Kr * texture(env, r)",
    mirror_truth,
    footprint=True,
    gl=True,
    gathers=True,
    glsl="mirror.glsl",
)
