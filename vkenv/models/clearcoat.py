"""glTF's KHR_materials_clearcoat: a clear dielectric coat over the metallic-roughness
material (the ``clearcoat`` model), as the extension and the Khronos sample viewer layer
it: the light the glTF material reflects (`vkenv.models.pbr`), less the coat's Fresnel
share, plus the coat's own GGX lobe (F0 0.04, its own roughness and normal) from the
prefiltered map, scaled by the split-sum table (shaders/glsl/models/clearcoat.glsl):

    coated = base * (1 - clearcoat * F(n_c . v)) + clearcoat * (0.04 A + B)(n_c . v, r_c) * L

| field | glTF | range |
|---|---|---|
| clearcoat: the coat's strength | clearcoatFactor, times clearcoatTexture's R | 0-1 |
| clearcoat_roughness: its GGX roughness | clearcoatRoughnessFactor, times its texture's G | 0-1 |
| clearcoat_normal_scale: its normal map's xy scale | clearcoatNormalTexture.scale | 0-10 |

Without a coat normal map the coat follows the surface's own normal, not the base's map.

Traced (shaders/glsl/trace.glsl, docs/traced.md), the layering is exact rather than
split-sum: the metal-rough BRDF times 1 - clearcoat F(n_c . v), plus the coat's GGX lobe
times clearcoat, each on its own normal. Its own truth (``truth_brdf = "own"``) is that
layering as a Mitsuba plugin (`vkenv.truth_pbr.own_bsdf`).

Truth: Mitsuba's principled BSDF with its clearcoat lobe, ``clearcoat`` = 4 x the
coat's strength (Disney's coat, which Mitsuba's is, weighs its lobe by a quarter: at 1
it would reflect a quarter of glTF's) and ``clearcoat_gloss`` from the coat's roughness
(Mitsuba's coat alpha runs from 0.1 at gloss 0 to 0.001 at 1; glTF's is roughness², so
coats rougher than 0.316 take gloss 0). It is a loose truth: Disney's coat is a GTR1 lobe
added over a base it does not dim, glTF's a GGX lobe over a base dimmed by the coat's
Fresnel; docs/pbr.md gives the difference measured.
"""

from __future__ import annotations

from typing import Any

from ..schema import Spec
from .base import Field, MaterialModel, chain_levels, rough_truth
from .pbr import MODEL as PBR
from .pbr import TEXTURES as PBR_TEXTURES
from .pbr import brdf_values as pbr_brdf_values
from .pbr import bsdf as pbr_bsdf
from .pbr import record as pbr_record

FIELDS = (
    Field(
        "clearcoat",
        0.0,
        Spec("number", "the clear coat's strength (clearcoat)", lo=0, hi=1, flag="--clearcoat"),
    ),
    Field(
        "clearcoat_roughness",
        0.0,
        Spec(
            "number",
            "the clear coat's GGX roughness (clearcoat)",
            lo=0,
            hi=1,
            flag="--clearcoat-roughness",
        ),
    ),
    Field(
        "clearcoat_normal_scale",
        1.0,
        Spec("number", "the clear coat's normal map's scale (clearcoat)", lo=0, hi=10),
    ),
)
TEXTURES = (
    *PBR_TEXTURES,
    ("clearcoat", "rgba8"),  # R
    ("clearcoat_roughness", "rgba8"),  # G
    ("clearcoat_normal", "rgba8"),
)


def record(m: Any, mesh: Any = None) -> tuple[float, ...]:
    """The pbr model's record, then vec4 4: (clearcoat, its roughness, its normal map's
    scale, 1 where the object's glTF material has a coat normal map)."""
    s = getattr(mesh, "surface", None) if m.maps else None
    normal = s is not None and "clearcoat_normal" in s.maps()
    return (*pbr_record(m, mesh), m.clearcoat, m.clearcoat_roughness,
            m.clearcoat_normal_scale, float(normal))  # fmt: skip


def bsdf(m: Any, mesh: Any = None) -> dict:
    """Mitsuba's principled BSDF of the base (`vkenv.truth_pbr`) with its clearcoat lobe
    (textured coats are read at their factors)."""
    base = pbr_bsdf(m, mesh)
    inner = base["bsdf"] if base["type"] == "normalmap" else base
    gloss = (0.1 - m.clearcoat_roughness**2) / (0.1 - 0.001)
    inner["clearcoat"] = 4.0 * float(m.clearcoat)  # Disney's coat: a quarter weight
    inner["clearcoat_gloss"] = float(min(1.0, max(0.0, gloss)))
    return base


def brdf_values(m: Any) -> tuple[float, ...]:
    """What traced rays shade a surface of ``m`` with (shaders/glsl/trace.glsl): the pbr
    model's values, then the coat's strength, roughness and normal map's scale (the
    file's coat textures multiply the first two at each surface)."""
    return (*pbr_brdf_values(m), float(m.clearcoat), float(m.clearcoat_roughness),
            float(m.clearcoat_normal_scale))  # fmt: skip


def own_bsdf(m: Any, mesh: Any = None) -> dict:
    """The coat over the metal-rough BRDF exactly as traced rays shade it (`vkenv.truth_pbr`'s
    ``vkenv_metal_rough``, with the file's coat textures)."""
    from ..truth_pbr import own_bsdf

    return own_bsdf(m, mesh, coat=brdf_values(m)[6:])


def from_gltf(ext: Any, read: Any) -> tuple[dict, dict]:
    """The material's fields and textures from the extension's JSON (``read``: a texture
    of a textureInfo, by slot)."""
    fields = {
        "clearcoat": min(1.0, max(0.0, float(ext.clearcoatFactor or 0.0))),
        "clearcoat_roughness": min(1.0, max(0.0, float(ext.clearcoatRoughnessFactor or 0.0))),
    }
    maps = {
        "clearcoat": read(ext.clearcoatTexture, "clearcoat"),
        "clearcoat_roughness": read(ext.clearcoatRoughnessTexture, "clearcoatRoughness"),
        "clearcoat_normal": read(ext.clearcoatNormalTexture, "clearcoatNormal"),
    }
    normal = ext.clearcoatNormalTexture
    if normal is not None and normal.scale is not None:
        fields["clearcoat_normal_scale"] = min(10.0, max(0.0, float(normal.scale)))
    return fields, {k: t for k, t in maps.items() if t is not None}


MODEL = MaterialModel(
    "clearcoat",
    9,
    chain_levels,
    "glTF metallic-roughness with KHR_materials_clearcoat: a clear GGX coat of its own "
    "strength, roughness and normal over the pbr material (split-sum, docs/pbr.md)",
    rough_truth,
    prefiltered=True,
    fields=(*PBR.fields, "clearcoat", "clearcoat_roughness", "clearcoat_normal_scale"),
    gathers=True,
    principled=True,
    shading="pbr",
    record=record,
    bsdf=bsdf,
    own_bsdf=own_bsdf,
    lobes=("specular", "diffuse", "coat"),
    albedo=PBR.albedo,
    textures=TEXTURES,
    brdf_values=brdf_values,
    glsl="clearcoat.glsl",
    gltf="KHR_materials_clearcoat",
    from_gltf=from_gltf,
)
