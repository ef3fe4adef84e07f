"""What a material model is: `MaterialModel`, one record a model (the modules of this
package each make one), the `Field`s a model brings to `vkenv.materials.Material`, and
what models share: how far down the mip chain they read (`Reach`), the record every
model's data block starts with (`lobe_record`) and the path tracer's conductor."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..schema import Spec

# A `vkenv.materials.Material` (made of the models' fields: named here by what it is, not
# imported, so that the models sit below the class made from them).
Material = Any


@dataclass(frozen=True)
class Field:
    """A field of `vkenv.materials.Material` a model brings: its name, default and `Spec`
    (kind, range, help, command-line flag)."""

    name: str
    default: Any
    spec: Spec


@dataclass(frozen=True)
class Reach:
    """How far down a cube's mip chain one object's material reads: ``levels`` of a chain
    of ``full``, and why (None: nothing worth saying, as for a mirror's level 0)."""

    levels: int
    why: str | None


def lod_levels(m: Material, curved: bool, full: int) -> Reach:
    return Reach(min(full, math.ceil(m.lod) + 1), f"reads level {m.lod:g}")


def implicit_levels(m: Material, curved: bool, full: int) -> Reach:
    if curved:
        return Reach(
            full,
            f"({m.model}) is curved: near its silhouette the implicit level of detail "
            "reaches the last level",
        )
    return Reach(1, None)  # flat: the pixel's footprint, counted with the skybox's


def chain_levels(m: Material, curved: bool, full: int) -> Reach:
    return Reach(full, f"({m.model}) samples the whole chain")


def one_level(m: Material, curved: bool, full: int) -> Reach:
    return Reach(1, None)


def no_constants(m: Material) -> dict[str, int]:
    return {}


def lobe_record(m: Material, mesh: Any = None) -> tuple[float, ...]:
    """The record every model starts with (shaders/glsl/material_records.glsl): vec4 0
    (Kr, roughness), vec4 1 (the blurred level, 0, 0, 0)."""
    return (*m.kr, m.roughness, m.lod, 0.0, 0.0, 0.0)


def kr_albedo(m: Material) -> tuple[float, float, float]:
    return tuple(float(c) for c in m.kr)


def mirror_truth(m: Material) -> float:
    return 0.0


def rough_truth(m: Material) -> float:
    return m.roughness


def conductor_bsdf(m: Material, mesh: Any = None) -> dict:
    """The path tracer's conductor of ``m`` (Mitsuba's): Fresnel 1 and reflectance Kr,
    smooth where the model's truth roughness is 0, rough GGX (alpha = roughness²)."""
    kr = {"type": "rgb", "value": [float(c) for c in m.kr]}
    rough = float(m.spec.truth(m))
    if rough <= 0.0:
        return {"type": "conductor", "material": "none", "specular_reflectance": kr}
    return {
        "type": "roughconductor",
        "material": "none",
        "distribution": "ggx",
        "alpha": rough * rough,
        "specular_reflectance": kr,
    }


@dataclass(frozen=True)
class MaterialModel:
    """One reflection model: everything vkenv decides about it, in one record.

    name : the scene's ``material.model``.
    shader_id : reflect.frag's MATERIAL specialisation constant (one pipeline per model).
    reach : how many of the cube's mip levels an object with it reads (`Reach`).
    footprint : it reads the environment at the pixel's own footprint where the surface is
        flat (the implicit level of detail of ``texture()``), as the skybox does.
    prefiltered : it reads the GGX-prefiltered map.
    gl : the OpenGL comparison backend runs it (the lecture's GLSL 400 shaders).
    truth : what the path tracer renders for it (`vkenv.truth`): the GGX roughness of a
        conductor with reflectance Kr and Fresnel 1 (0: a perfect mirror); None for a
        diagnostic, which has no truth. Required: a new model must say.
    bsdf : the path tracer's BSDF for a material of it and the object's mesh (a Mitsuba
        dict): the conductor of ``truth`` unless the model says otherwise.
    own_bsdf : where ``bsdf`` is a loose match (Mitsuba's principled for glTF's BRDF),
        the model's own BRDF as a Mitsuba plugin, exactly as traced rays shade it: the
        truth with ``truth_brdf = "own"`` (`vkenv.truth.path_trace`); None: ``bsdf``.
    fields : the material fields it reads, besides ``model`` and ``kr``.
    constants : its specialisation constants by `vkenv.uniforms.ShaderConstants` field
        (the mc model's samples and filtered).
    work : environment samples a pixel takes (bounds a frame's submissions:
        `vkenv.budget.frame_bands`).
    gathers : it gathers reflected light (a reflection technique serves it: it reads
        the environment or a dynamic map, its mip chain or prefiltered levels); the
        diagnostics do not.
    principled : it is the glTF metallic-roughness material: drawn with its textures
        (`vkenv.passes.surfaces`), path-traced as Mitsuba's principled BSDF.
    shading : the shader variant's way of computing light (`vkenv.variants.AXES`):
        ``maps`` (reflect.frag's model switch, by ``shader_id``) or ``pbr``.
    record : its data block, the values of its material record (whole vec4s; set 0's
        storage buffer, shaders/glsl/material_records.glsl) from a material and the
        object's mesh.
    lobes : the lobes it reflects light by ("specular", "diffuse"); none for a diagnostic.
    textures : the texture slots of a glTF material it reads, each with the format its
        texels are decoded in (`vkenv.passes.surfaces`: set 2 of its shader variant).
    traceable : its reflections can be traced through the scene (render.reflections =
        traced); hittable : a traced ray that meets it is shaded as it.
    glsl : its GLSL file under shaders/glsl/models/ (a model of the pbr family: its
        ``NAME_layer(light, hit)`` over the glTF material's light; shaders/glsl/models.glsl
        includes it).
    gltf : the glTF material extension it reads (``KHR_materials_clearcoat``): a material
        of a file using it is this model; ``from_gltf`` takes the extension's JSON and a
        reader of its textures (info, slot -> texture or None) and gives the material's
        fields and its textures by slot.
    albedo : the material's own colour in [0, 1] (RGB), a denoiser's albedo guide
        (`vkenv.denoise`): Kr unless the model says otherwise.
    brdf_values : where traced rays shade a surface of it with glTF's metallic-roughness
        BRDF (shaders/glsl/trace.glsl's metal-rough, Kr tinting it): its base colour (3),
        metallic, 1 to add multiple scattering, and roughness, then where its lobes have a
        ``coat`` the clear coat's strength, roughness and normal map's scale; None: a
        conductor's (Kr, Fresnel 1, GGX of the ``truth`` roughness). `brdf` names which.
    summary : one line for ``--help`` and the docs.
    """

    name: str
    shader_id: int
    reach: Callable[[Material, bool, int], Reach]
    summary: str
    truth: Callable[[Material], float] | None
    footprint: bool = False
    prefiltered: bool = False
    gl: bool = False
    fields: tuple[str, ...] = ()
    constants: Callable[[Material], dict[str, int]] = field(default=no_constants)
    work: Callable[[Material], int] = field(default=lambda m: 1)
    gathers: bool = False
    principled: bool = False
    shading: str = "maps"
    record: Callable[[Material, Any], tuple[float, ...]] = field(default=lobe_record)
    bsdf: Callable[[Material, Any], dict] = field(default=conductor_bsdf)
    own_bsdf: Callable[[Material, Any], dict] | None = None
    lobes: tuple[str, ...] = ("specular",)
    textures: tuple[tuple[str, str], ...] = ()
    traceable: bool = True
    hittable: bool = True
    glsl: str = ""
    gltf: str = ""
    from_gltf: Callable[[Any, Callable[[Any, str], Any]], tuple[dict, dict]] | None = None
    albedo: Callable[[Material], tuple[float, float, float]] = field(default=kr_albedo)
    brdf_values: Callable[[Material], tuple[float, ...]] | None = None

    @property
    def brdf(self) -> str:
        """The BRDF traced rays shade a surface of it with: ``metal-rough`` where it has
        ``brdf_values``, else ``conductor``."""
        return "metal-rough" if self.brdf_values is not None else "conductor"
