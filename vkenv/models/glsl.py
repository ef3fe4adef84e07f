"""shaders/glsl/models.glsl, made from the registry (tools/compile_shaders.py writes it
and its ``--check`` refuses a stale one): the table of models by id; for the pbr family
(PBR variants) set 2's texture slots beyond the glTF core's
(`SLOT_BINDINGS`), its models' GLSL and the switch that layers one
over the glTF material (``NAME_layer(light, hit)``); for the others, their GLSL
(``MaterialModel.glsl``, under shaders/glsl/models/) and the switch between their
``NAME_shade(hit)``, both by MATERIAL id."""

from __future__ import annotations

from . import MODELS, SLOT_BINDINGS

HEADER = """\
// Made by tools/compile_shaders.py from the material models (vkenv/models): set 2's
// texture slots beyond the glTF core's, the models' own GLSL, and the layers models of
// the pbr family put over the glTF material. Do not edit: edit the model's module
// (vkenv/models/) and its GLSL (shaders/glsl/models/).
#ifndef VKENV_MODELS_GLSL
#define VKENV_MODELS_GLSL
"""


def _table() -> list[str]:
    lines = ["// The material models, by their MATERIAL id (vkenv/models):"]
    for m in sorted(MODELS.values(), key=lambda m: m.shader_id):
        lines.append(f"//   {m.shader_id} {m.name:12s} {m.summary}")
    return lines


def _switch(shading: str, head: str, branch: str, tail: list[str]) -> list[str]:
    """The models of ``shading``'s GLSL files included, then a function (``head``) with a
    branch by MATERIAL id for each that has GLSL (``branch``, formatted with its name),
    ending with ``tail``."""
    models = [m for m in MODELS.values() if m.shading == shading and m.glsl]
    lines = [f'#include "models/{f}"' for f in dict.fromkeys(m.glsl for m in models)]
    lines += ["", head]
    for m in models:
        lines.append(f"    if (MATERIAL == {m.shader_id}) {{  // {m.name}")
        lines.append("        " + branch.format(name=m.name))
        lines.append("    }")
    return [*lines, *tail, "}"]


def models_glsl() -> str:
    """The text of shaders/glsl/models.glsl: under PBR the pbr family's slots, GLSL and
    layers; else the switch's models' GLSL and the switch."""
    lines = [HEADER, *_table(), "", "#ifdef PBR"]
    for slot, b in SLOT_BINDINGS.items():
        if b > 5:  # the core's four, the table and the irradiance are material.glsl's
            lines.append(f"layout(set = 2, binding = {b}) uniform sampler2D {slot}_map;")
    lines += _switch(
        "pbr",
        "// the light a model of the pbr family reflects, from the glTF material's\n"
        "vec3 pbr_layers(vec3 light, PbrHit hit) {",
        "light = {name}_layer(light, hit);",
        ["    return light;"],
    )
    lines += ["", "#else"]
    lines += _switch(
        "maps",
        "// what the object's model draws, by its MATERIAL id\nvec4 maps_shade(MapsHit hit) {",
        "return {name}_shade(hit);",
        ["    return lit(vec3(1.0, 0.0, 1.0));  // no model has this id"],
    )
    lines += ["", "#endif", "", "#endif"]
    return "\n".join(lines) + "\n"
