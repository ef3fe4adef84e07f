"""The lecture's reflective materials and named metal colours for ``Kr``.

``Kr`` presets are normal-incidence reflectances (F0) in linear RGB from
N. Hoffman, "Physics and Math of Shading", SIGGRAPH 2015 course *Physically Based Shading
in Theory and Practice*, the table also printed as Table 9.2 of *Real-Time Rendering*,
4th ed. (Akenine-Möller et al., 2018). ``mirror`` is the ideal reflector of the lecture.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .schema import Spec, check_instance, spec_field

KR_PRESETS: dict[str, tuple[float, float, float]] = {
    "mirror": (1.0, 1.0, 1.0),
    "gold": (1.000, 0.782, 0.344),
    "silver": (0.972, 0.960, 0.915),
    "copper": (0.955, 0.638, 0.538),
    "aluminium": (0.913, 0.922, 0.924),
    "chrome": (0.549, 0.556, 0.554),
    "iron": (0.562, 0.565, 0.578),
    "titanium": (0.542, 0.497, 0.449),
    "nickel": (0.660, 0.609, 0.526),
    "platinum": (0.673, 0.637, 0.585),
    "brass": (0.910, 0.778, 0.423),
    "zinc": (0.664, 0.824, 0.850),
}

MAX_MC_SAMPLES = 4096

# The lecture reads its blurred level at textureLod(.., 7).
DEFAULT_BLUR_LOD = 7.0


def _model_names() -> tuple[str, ...]:
    return tuple(MATERIAL_MODELS)


def _presets() -> dict[str, tuple[float, float, float]]:
    return KR_PRESETS


@dataclass(frozen=True)
class Material:
    """One object's reflection model.

    model : how the reflected light is read, one of `MATERIAL_MODELS` (each record's
        ``summary`` says what it computes): the lecture's ``mirror``, ``lod`` and
        ``blend``; the GGX lobe by importance sampling (``mc``) or from the prefiltered
        map (``prefiltered``); the diagnostics ``direction``, ``normal`` and ``depth``.
    kr : linear RGB reflectance multiplying the result.
    lod : the blurred mip level read by ``lod`` and ``blend`` (clamped to the chain).
    roughness : blend weight of the blurred level (``blend``), the GGX roughness (``mc``,
        ``prefiltered``; alpha = roughness^2), in [0, 1].
    samples : GGX importance samples per pixel of ``mc``.
    filtered : ``mc`` reads each sample at its filtered-importance-sampling mip level
        (Krivanek and Colbert 2008) instead of level 0.
    base_colour, metallic : the glTF metallic-roughness material (``pbr``): linear RGB
        base colour and metalness, multiplied by the glTF file's textures where ``maps``.
    maps : ``pbr`` reads the textures (base colour, metallic-roughness, normal, occlusion)
        of the object's glTF material; a shape or a file without them reads none.
    multiscatter : ``pbr`` adds the light a rough lobe loses to single scattering
        (Fdez-Agüera 2019: a white furnace stays white); off, the single-scattering lobe
        the path tracer's microfacet BSDFs compute.
    """

    model: str = spec_field(
        "mirror",
        Spec(
            "choice",
            "reflection model (the README's table and docs/pbr.md say what each computes)",
            choices=_model_names,
            flag="--material",
        ),
    )
    kr: tuple[float, float, float] = spec_field(
        KR_PRESETS["mirror"],
        Spec(
            "colour", "reflectance Kr: a metal preset or linear RGB", choices=_presets, flag="--kr"
        ),
    )
    lod: float = spec_field(
        DEFAULT_BLUR_LOD,
        Spec("number", "blurred mip level of lod and blend", lo=0, hi=32, flag="--lod"),
    )
    roughness: float = spec_field(
        0.0,
        Spec(
            "number",
            "blend weight (blend); GGX roughness (mc, prefiltered)",
            lo=0,
            hi=1,
            flag="--roughness",
        ),
    )
    samples: int = spec_field(
        64,
        Spec(
            "integer",
            "GGX importance samples per pixel (mc)",
            lo=1,
            hi=MAX_MC_SAMPLES,
            flag="--mc-samples",
        ),
    )
    filtered: bool = spec_field(
        True,
        Spec("bool", "read each mc sample at its filtered-importance-sampling level", flag="--fis"),
    )
    base_colour: tuple[float, float, float] = spec_field(
        (1.0, 1.0, 1.0),
        Spec(
            "colour",
            "base colour (pbr): a metal's reflectance at normal incidence, a dielectric's "
            "diffuse albedo; linear RGB or a metal preset",
            choices=_presets,
            flag="--base-colour",
        ),
    )
    metallic: float = spec_field(
        1.0,
        Spec("number", "metalness (pbr): 0 a dielectric, 1 a metal", lo=0, hi=1, flag="--metallic"),
    )
    maps: bool = spec_field(
        True,
        Spec("bool", "read the textures of the object's glTF material (pbr)", flag="--maps"),
    )
    multiscatter: bool = spec_field(
        True,
        Spec(
            "bool",
            "add the energy of multiple scattering between microfacets (pbr; off: single "
            "scattering, what the path tracer's BSDFs compute)",
            flag="--multiscatter",
        ),
    )

    def __post_init__(self) -> None:
        check_instance(self)

    @classmethod
    def cross_check(cls, values: dict, at: object) -> None:
        pass

    @property
    def spec(self) -> MaterialModel:
        """This material's model record."""
        return MATERIAL_MODELS[self.model]


@dataclass(frozen=True)
class Reach:
    """How far down a cube's mip chain one object's material reads: ``levels`` of a chain
    of ``full``, and why (None: nothing worth saying, as for a mirror's level 0)."""

    levels: int
    why: str | None


def _lod_levels(m: Material, curved: bool, full: int) -> Reach:
    return Reach(min(full, math.ceil(m.lod) + 1), f"reads level {m.lod:g}")


def _implicit_levels(m: Material, curved: bool, full: int) -> Reach:
    if curved:
        return Reach(
            full,
            f"({m.model}) is curved: near its silhouette the implicit level of detail "
            "reaches the last level",
        )
    return Reach(1, None)  # flat: the pixel's footprint, counted with the skybox's


def _blend_levels(m: Material, curved: bool, full: int) -> Reach:
    # blend reads texture() too, with its implicit level of detail.
    return _implicit_levels(m, curved, full) if curved else _lod_levels(m, curved, full)


def _chain_levels(m: Material, curved: bool, full: int) -> Reach:
    return Reach(full, f"({m.model}) samples the whole chain")


def _mc_levels(m: Material, curved: bool, full: int) -> Reach:
    return _chain_levels(m, curved, full) if m.filtered else Reach(1, None)


def _one_level(m: Material, curved: bool, full: int) -> Reach:
    return Reach(1, None)


def _no_constants(m: Material) -> dict[str, int]:
    return {}


def _mc_constants(m: Material) -> dict[str, int]:
    return {"samples": m.samples, "filtered": int(m.filtered)}


def lobe_record(m: Material, mesh: Any = None) -> tuple[float, ...]:
    """The record every model starts with (material_records.glsl): vec4 0 (Kr,
    roughness), vec4 1 (the blurred level, 0, 0, 0)."""
    return (*m.kr, m.roughness, m.lod, 0.0, 0.0, 0.0)


def pbr_record(m: Material, mesh: Any = None) -> tuple[float, ...]:
    """The pbr model's record: the lobe's, then vec4 2 (base colour, 1 to add multiple
    scattering) and vec4 3 (metallic, and the glTF file's normal scale, occlusion
    strength and 1 where a normal map is bound, where the material reads the file's
    maps of ``mesh``)."""
    s = getattr(mesh, "surface", None) if m.maps else None
    normal = s is not None and s.normal_map is not None
    scale = s.normal_scale if normal else 1.0
    occlusion = s.occlusion_strength if s is not None and s.occlusion_map is not None else 0.0
    return (
        *lobe_record(m),
        *m.base_colour,
        float(m.multiscatter),
        m.metallic,
        scale,
        occlusion,
        float(normal),
    )


def _mirror_truth(m: Material) -> float:
    return 0.0


def _rough_truth(m: Material) -> float:
    return m.roughness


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
    fields : the material fields it reads, besides ``model`` and ``kr``.
    constants : its specialisation constants by `vkenv.uniforms.ShaderConstants` field
        (the mc model's samples and filtered).
    work : environment samples a pixel takes (bounds a frame's submissions:
        `vkenv.budget.frame_bands`).
    gathers : it gathers reflected light (a reflection technique serves it: it reads
        the environment or a dynamic map, its mip chain or prefiltered levels); the
        diagnostics do not.
    principled : it is the glTF metallic-roughness material: drawn with its textures
        (`vkenv.passes.surfaces`), path-traced as Mitsuba's principled BSDF
        (`vkenv.truth`); ``truth`` gives its roughness.
    shading : the shader variant's way of computing light (`vkenv.variants.AXES`):
        ``maps`` (reflect.frag's model switch, by ``shader_id``) or ``pbr``.
    record : its data block, the values of its material record (whole vec4s; set 0's
        storage buffer, material_records.glsl) from a material and the object's mesh.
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
    constants: Callable[[Material], dict[str, int]] = field(default=_no_constants)
    work: Callable[[Material], int] = field(default=lambda m: 1)
    gathers: bool = False
    principled: bool = False
    shading: str = "maps"
    record: Callable[[Material, Any], tuple[float, ...]] = field(default=lobe_record)


# The lecture's three models, then the alternatives measured against the ground truth
# (docs/accuracy.md), then the diagnostic that writes the reflected direction. The shader
# ids are reflect.frag's MATERIAL values (tests/test_shaders.py holds the two together).
MATERIAL_MODELS: dict[str, MaterialModel] = {
    m.name: m
    for m in (
        MaterialModel(
            "mirror",
            0,
            _implicit_levels,
            "Kr * texture(env, r)",
            _mirror_truth,
            footprint=True,
            gl=True,
            gathers=True,
        ),
        MaterialModel(
            "lod",
            1,
            _lod_levels,
            "Kr * textureLod(env, r, lod)",
            _mirror_truth,  # a fixed blur of a mirror: the truth it approximates
            gl=True,
            fields=("lod",),
            gathers=True,
        ),
        MaterialModel(
            "blend",
            2,
            _blend_levels,
            "Kr * (texture * (1 - roughness) + textureLod(.., lod) * roughness)",
            _rough_truth,
            footprint=True,
            gl=True,
            fields=("lod", "roughness"),
            gathers=True,
        ),
        MaterialModel(
            "mc",
            3,
            _mc_levels,
            "Kr * GGX lobe by per-pixel importance sampling",
            _rough_truth,
            fields=("roughness", "samples", "filtered"),
            constants=_mc_constants,
            # an mc sample (importance sampling, its level, the lookup) costs about two
            # prefilter samples: bands of half the rows keep a band near 0.5 s on lavapipe
            work=lambda m: 2 * m.samples,
            gathers=True,
        ),
        MaterialModel(
            "prefiltered",
            4,
            _chain_levels,
            "Kr * textureLod(GGX-prefiltered map, r, level of roughness) (+ bright sources "
            "per pixel with environment.prefilter = sun)",
            _rough_truth,
            prefiltered=True,
            fields=("roughness",),
            gathers=True,
        ),
        MaterialModel(
            "direction", 5, _one_level, "the world-space reflected direction (diagnostic)", None
        ),
        MaterialModel("normal", 6, _one_level, "the world-space normal (AOV)", None),
        MaterialModel("depth", 7, _one_level, "the view-space depth and object number (AOV)", None),
        MaterialModel(
            "pbr",
            8,
            _chain_levels,
            "glTF metallic-roughness: base colour, metallic, roughness (and the glTF "
            "file's textures, normal and occlusion maps); GGX specular from the prefiltered "
            "map with multiple scattering, diffuse from the irradiance (docs/pbr.md)",
            _rough_truth,
            prefiltered=True,
            fields=("roughness", "base_colour", "metallic", "maps", "multiscatter"),
            gathers=True,
            principled=True,
            shading="pbr",
            record=pbr_record,
        ),
    )
}
GL_MODELS = tuple(n for n, m in MATERIAL_MODELS.items() if m.gl)
