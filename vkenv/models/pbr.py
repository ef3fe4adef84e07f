"""glTF 2.0's metallic-roughness material (the ``pbr`` model; docs/pbr.md): base colour,
metallic and roughness, with the glTF file's textures, normal and occlusion maps; GGX
specular from the prefiltered map scaled by the split-sum table, with multiple
scattering, and a Lambertian diffuse lit by the irradiance cube (shaders/glsl/pbr.glsl;
vkenv/pbr.py is its CPU reference). Its truth: Mitsuba's principled BSDF
(vkenv/truth_pbr.py says how the fields map)."""

from __future__ import annotations

from typing import Any

from ..schema import Spec
from .base import Field, MaterialModel, chain_levels, lobe_record, rough_truth
from .common import presets

FIELDS = (
    Field(
        "base_colour",
        (1.0, 1.0, 1.0),
        Spec(
            "colour",
            "base colour (pbr): a metal's reflectance at normal incidence, a dielectric's "
            "diffuse albedo; linear RGB or a metal preset",
            choices=presets,
            flag="--base-colour",
        ),
    ),
    Field(
        "metallic",
        1.0,
        Spec("number", "metalness (pbr): 0 a dielectric, 1 a metal", lo=0, hi=1, flag="--metallic"),
    ),
    Field(
        "maps",
        True,
        Spec("bool", "read the textures of the object's glTF material (pbr)", flag="--maps"),
    ),
    Field(
        "multiscatter",
        True,
        Spec(
            "bool",
            "add the energy of multiple scattering between microfacets (pbr; off: single "
            "scattering, what the path tracer's BSDFs compute)",
            flag="--multiscatter",
        ),
    ),
)
# glTF 2.0: the base colour texture is sRGB-encoded, the others linear
TEXTURES = (
    ("base_colour", "rgba8-srgb"),
    ("metallic_roughness", "rgba8"),
    ("normal", "rgba8"),
    ("occlusion", "rgba8"),
)


def record(m: Any, mesh: Any = None) -> tuple[float, ...]:
    """The lobe's record, then vec4 2 (base colour, 1 to add multiple scattering) and
    vec4 3 (metallic, and the glTF file's normal scale, occlusion strength and 1 where a
    normal map is bound, where the material reads the file's maps of ``mesh``)."""
    s = getattr(mesh, "surface", None) if m.maps else None
    normal = s is not None and s.normal_map is not None
    scale = s.normal_scale if normal else 1.0
    occlusion = s.occlusion_strength if s is not None and s.occlusion_map is not None else 0.0
    return (*lobe_record(m), *m.base_colour, float(m.multiscatter), m.metallic, scale,
            occlusion, float(normal))  # fmt: skip


def base_colour_albedo(m: Any) -> tuple[float, float, float]:
    """The base colour (the glTF file's texture, where it has one, is not read)."""
    return tuple(float(c) for c in m.base_colour[:3])


def brdf_values(m: Any) -> tuple[float, ...]:
    """What traced rays shade a surface of ``m`` with (shaders/glsl/trace.glsl's
    metal-rough BRDF): base colour, metallic, multiple scattering (1: added) and
    roughness, the factors (the file's textures multiply them at each surface:
    `vkenv.tracemaps.surface_maps`)."""
    return (*(float(c) for c in m.base_colour[:3]), float(m.metallic), float(m.multiscatter),
            float(m.roughness))  # fmt: skip


def bsdf(m: Any, mesh: Any = None) -> dict:
    from ..truth_pbr import principled_bsdf

    return principled_bsdf(m, mesh)


def own_bsdf(m: Any, mesh: Any = None) -> dict:
    from ..truth_pbr import own_bsdf

    return own_bsdf(m, mesh)


MODEL = MaterialModel(
    "pbr",
    8,
    chain_levels,
    "glTF metallic-roughness: base colour, metallic, roughness (and the glTF "
    "file's textures, normal and occlusion maps); GGX specular from the prefiltered "
    "map with multiple scattering, diffuse from the irradiance (docs/pbr.md)",
    rough_truth,
    prefiltered=True,
    fields=("roughness", "base_colour", "metallic", "maps", "multiscatter"),
    gathers=True,
    principled=True,
    shading="pbr",
    record=record,
    bsdf=bsdf,
    own_bsdf=own_bsdf,
    lobes=("specular", "diffuse"),
    textures=TEXTURES,
    albedo=base_colour_albedo,
    brdf_values=brdf_values,
)
