"""The diagnostic models: per-pixel data drawn in place of shading (the AOVs and the
reference integrator's input). They reflect nothing, so the path tracer has no truth for
them, rays neither trace from them nor shade them."""

from __future__ import annotations

from .base import MaterialModel, one_level

FIELDS = ()
_NONE = {"lobes": (), "traceable": False, "hittable": False, "glsl": "diagnostics.glsl"}
DIRECTION = MaterialModel(
    "direction", 5, one_level, "the world-space reflected direction (diagnostic)", None, **_NONE
)
NORMAL = MaterialModel("normal", 6, one_level, "the world-space normal (AOV)", None, **_NONE)
DEPTH = MaterialModel(
    "depth", 7, one_level, "the view-space depth and object number (AOV)", None, **_NONE
)
MODELS = (DIRECTION, NORMAL, DEPTH)
