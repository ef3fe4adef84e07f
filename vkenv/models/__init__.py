"""The material models, one module each (its fields, capabilities, data block, truth and
summary: `vkenv.models.base.MaterialModel`), registered here one line a model in the
order the README's table lists them; `vkenv.materials.Material` is made of their fields.
A new model is a module and its line (its GLSL joins reflect.frag's switch or its own
shader variant, shaders/glsl)."""

from __future__ import annotations

from ..schema import Spec
from . import blend, clearcoat, common, diagnostics, lod, mc, mirror, pbr, prefiltered
from .base import Field, MaterialModel

_MODULES = (
    mirror,
    lod,
    blend,
    mc,
    prefiltered,
    diagnostics,
    pbr,
    clearcoat,
)


def _models() -> dict[str, MaterialModel]:
    out: dict[str, MaterialModel] = {}
    for module in _MODULES:
        for m in getattr(module, "MODELS", None) or (module.MODEL,):
            if m.name in out or m.shader_id in {o.shader_id for o in out.values()}:
                raise ValueError(f"material model {m.name!r} (id {m.shader_id}) registered twice")
            out[m.name] = m
    return out


MODELS: dict[str, MaterialModel] = _models()
MODEL_FIELD = Field(
    "model",
    "mirror",
    Spec(
        "choice",
        "reflection model (the README's table and docs/pbr.md say what each computes)",
        choices=lambda: tuple(MODELS),
        flag="--material",
    ),
)
# the texture slots of set 2 (`vkenv.passes.surfaces`), each once, with its format, in
# the order the models list them
TEXTURE_SLOTS: tuple[tuple[str, str], ...] = tuple(
    dict.fromkeys(t for m in MODELS.values() for t in m.textures)
)
# each slot's binding in set 2: the core's four at 0-3, then after the split-sum table and
# the irradiance (bindings 4 and 5) the others from 6 (material.glsl, models.glsl)
SLOT_BINDINGS: dict[str, int] = {
    slot: b if b < 4 else b + 2 for b, (slot, _) in enumerate(TEXTURE_SLOTS)
}
# the glTF material extensions a model reads, by name
GLTF_EXTENSIONS: dict[str, MaterialModel] = {m.gltf: m for m in MODELS.values() if m.gltf}
# every model's fields, in the order of its module (which model, and the common ones first)
FIELDS = (MODEL_FIELD, *(f for module in (common, *_MODULES) for f in module.FIELDS))
