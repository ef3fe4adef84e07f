"""The GGX lobe read from the GGX-prefiltered map at the level of its roughness
(``Kr * textureLod(prefiltered, r, level)``), plus the bright sources split off the map,
per pixel, with environment.prefilter = sun. Its truth: rough GGX of that roughness."""

from __future__ import annotations

from .base import MaterialModel, chain_levels, rough_truth

FIELDS = ()
MODEL = MaterialModel(
    "prefiltered",
    4,
    chain_levels,
    "Kr * textureLod(GGX-prefiltered map, r, level of roughness) (+ bright sources "
    "per pixel with environment.prefilter = sun)",
    rough_truth,
    prefiltered=True,
    fields=("roughness",),
    gathers=True,
    glsl="prefiltered.glsl",
)
