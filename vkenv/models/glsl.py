"""shaders/glsl/models.glsl, made from the registry (tools/compile_shaders.py writes it
and its ``--check`` refuses a stale one): set 2's texture slots beyond the glTF core's
(`vkenv.passes.surfaces.SLOT_BINDINGS`), each model's GLSL (``MaterialModel.glsl``, under
shaders/glsl/models/), and the switch that layers a model of the pbr family over the
glTF material (its ``NAME_layer(light, hit)``, by its MATERIAL id)."""

from __future__ import annotations

from . import MODELS, TEXTURE_SLOTS

HEADER = """\
// Made by tools/compile_shaders.py from the material models (vkenv/models): set 2's
// texture slots beyond the glTF core's, the models' own GLSL, and the layers models of
// the pbr family put over the glTF material. Do not edit: edit the model's module
// (vkenv/models/) and its GLSL (shaders/glsl/models/).
#ifndef VKENV_MODELS_GLSL
#define VKENV_MODELS_GLSL
"""


def models_glsl() -> str:
    """The text of shaders/glsl/models.glsl."""
    lines = [HEADER]
    for b, (slot, _) in enumerate(TEXTURE_SLOTS):
        if b >= 4:  # after the core's four, the table and the irradiance (bindings 4, 5)
            lines.append(f"layout(set = 2, binding = {b + 2}) uniform sampler2D {slot}_map;")
    layered = [m for m in MODELS.values() if m.glsl and m.shading == "pbr"]
    lines += [f'#include "models/{m.glsl}"' for m in MODELS.values() if m.glsl]
    lines.append("")
    lines.append("// the light a model of the pbr family reflects, from the glTF material's")
    lines.append("vec3 pbr_layers(vec3 light, PbrHit hit) {")
    for m in layered:
        lines.append(f"    if (MATERIAL == {m.shader_id}) {{  // {m.name}")
        lines.append(f"        light = {m.name}_layer(light, hit);")
        lines.append("    }")
    lines.append("    return light;")
    lines.append("}")
    lines.append("")
    lines.append("#endif")
    return "\n".join(lines) + "\n"
