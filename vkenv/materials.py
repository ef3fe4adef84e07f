"""An object's material: `Material`, made of the fields the material models bring (one
module each, `vkenv.models`), and the registry of those models (`MATERIAL_MODELS`).

``Kr`` presets are normal-incidence reflectances (F0) in linear RGB (`KR_PRESETS`:
vkenv/models/common.py says where they come from); ``mirror`` is the ideal reflector of
the lecture.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from .models import FIELDS, MODELS
from .models.base import MaterialModel, Reach
from .models.common import KR_PRESETS
from .models.lod import DEFAULT_BLUR_LOD
from .models.mc import MAX_MC_SAMPLES
from .schema import check_instance, spec_field

__all__ = [
    "DEFAULT_BLUR_LOD",
    "GL_MODELS",
    "KR_PRESETS",
    "MATERIAL_MODELS",
    "MAX_MC_SAMPLES",
    "Material",
    "MaterialModel",
    "Reach",
]

MATERIAL_MODELS: dict[str, MaterialModel] = MODELS
GL_MODELS = tuple(n for n, m in MATERIAL_MODELS.items() if m.gl)


def _post_init(self: Any) -> None:
    check_instance(self)


def _cross_check(cls: type, values: dict, at: object) -> None:
    pass


def _spec(self: Any) -> MaterialModel:
    """This material's model record."""
    return MATERIAL_MODELS[self.model]


def _doc() -> str:
    lines = [
        "One object's reflection model: its ``model`` (one of `MATERIAL_MODELS`, each",
        "record's ``summary`` says what it computes) and the fields the models read, each",
        "brought by its model's module (`vkenv.models`):",
        "",
    ]
    lines += [f"{f.name} : {f.spec.help}." for f in FIELDS]
    return "\n".join(lines)


Material = dataclasses.make_dataclass(
    "Material",
    [(f.name, type(f.default), spec_field(f.default, f.spec)) for f in FIELDS],
    frozen=True,
    namespace={
        "__post_init__": _post_init,
        "cross_check": classmethod(_cross_check),
        "spec": property(_spec),
        "__doc__": _doc(),
        "__module__": __name__,
    },
)
