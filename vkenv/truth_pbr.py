"""The glTF metallic-roughness material as Mitsuba 3's ``principled`` BSDF: the truth the
pbr model is measured against (docs/pbr.md writes the mapping down).

base colour -> base_color (the texture decoded from sRGB, times the factor); metallic and
roughness -> metallic and roughness (the texture's blue and green channels times the
factors; Mitsuba's alpha is roughness², as glTF's); a dielectric's ior 1.5 -> specular 0.5
(Mitsuba's default, F0 = 0.04); no specular tint, sheen, clearcoat or transmission; the
normal map -> a ``normalmap`` wrapper (its scale baked into its texels). Occlusion is not
mapped: the path tracer traces the occlusion of the geometry itself (detail baked into a
map, as the shipped tiles' grooves, is missing from the truth). Mitsuba's BSDFs scatter
once between microfacets (no multiple-scattering energy) and its diffuse is Disney's,
with a retro-reflection at grazing angles, not glTF's Lambert: both differences are in the
errors quoted against it.

`own_bsdf` is the other truth (``truth_brdf = "own"``): the metal-rough BRDF exactly as
traced rays shade it (shaders/glsl/trace.glsl), single scattering, as a Mitsuba plugin
of its own (``vkenv_metal_rough``, registered for whichever variant runs): Kr times
Schlick's Fresnel from F0 (0.04 mixed to the base colour by metalness) times GGX
D G1(v) G1(l) / (4 n.v n.l), plus a Lambertian lobe of albedo (1 - metallic) x base x
(1 - E(n.v)), E the 0.04 specular's directional albedo from the split-sum table
(`vkenv.pbr.split_sum_table`, bilinear as the shader reads it). Against it, what is left
is sampling, not a difference of model. Python plugins are slow in ``scalar_rgb`` (about
50 us a sample); ``VKENV_TRUTH_VARIANT=llvm_ad_rgb`` (`vkenv.truth`) runs it 100x faster.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _bitmap(texels: np.ndarray) -> dict:
    import mitsuba as mi

    return {
        "type": "bitmap",
        "bitmap": mi.Bitmap(np.ascontiguousarray(texels, np.float32)),
        "raw": True,  # already linear
        "filter_type": "bilinear",
        "wrap_mode": "repeat",
    }


def _factors(material: Any, mesh: Any) -> tuple[dict, Any, Any, dict, Any]:
    """The base colour, metallic and roughness of ``material`` as Mitsuba textures (the
    file's textures of ``mesh`` times the factors where it reads its maps), its maps and
    its surface."""
    from .colour import srgb_to_linear

    surface = mesh.surface if mesh is not None and material.maps else None
    maps = surface.maps() if surface is not None else {}
    base: Any = {"type": "rgb", "value": [float(c) for c in material.base_colour]}
    metallic: Any = float(material.metallic)
    roughness: Any = float(material.roughness)
    if "base_colour" in maps:
        rgb = srgb_to_linear(maps["base_colour"].texels[..., :3] / 255.0)
        base = _bitmap(rgb * np.asarray(material.base_colour))
    if "metallic_roughness" in maps:
        mr = maps["metallic_roughness"].texels / 255.0
        metallic = _bitmap(mr[..., 2:3] * material.metallic)
        roughness = _bitmap(mr[..., 1:2] * material.roughness)
    return base, metallic, roughness, maps, surface


def principled_bsdf(material: Any, mesh: Any = None) -> dict:
    """The principled BSDF of ``material`` (a pbr `vkenv.materials.Material`), reading the
    textures of ``mesh`` (a glTF part) where the material reads its maps."""
    base, metallic, roughness, maps, surface = _factors(material, mesh)
    bsdf = {
        "type": "principled",
        "base_color": base,
        "metallic": metallic,
        "roughness": roughness,
        "specular": 0.5,
        "spec_tint": 0.0,
    }
    return _normal_mapped(bsdf, maps, surface)


def own_bsdf(material: Any, mesh: Any = None) -> dict:
    """The metal-rough BRDF of ``material`` as traced rays shade it (``vkenv_metal_rough``,
    `register`), single scattering, with ``mesh``'s textures and normal map."""
    base, metallic, roughness, maps, surface = _factors(material, mesh)
    kr = {"type": "rgb", "value": [float(c) for c in material.kr]}
    bsdf = {"type": PLUGIN, "base_color": base, "metallic": metallic, "roughness": roughness,
            "kr": kr}  # fmt: skip
    return _normal_mapped(bsdf, maps, surface)


def _normal_mapped(bsdf: dict, maps: dict, surface: Any) -> dict:
    """``bsdf`` under the surface's normal map, where it has one."""
    if "normal" in maps:
        n = maps["normal"].texels[..., :3] / 255.0 * 2 - 1
        n[..., :2] *= surface.normal_scale
        n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
        bsdf = {"type": "normalmap", "normalmap": _bitmap((n + 1) / 2), "bsdf": bsdf}
    return bsdf


PLUGIN = "vkenv_metal_rough"
_REGISTERED: set[str] = set()


def register(mi: Any) -> None:
    """Register ``vkenv_metal_rough`` (`own_bsdf`) with Mitsuba's current variant (once
    per variant: a plugin is a class of that variant's BSDF)."""
    variant = mi.variant()
    if variant in _REGISTERED:
        return
    cls = _metal_rough_class(mi)
    mi.register_bsdf(PLUGIN, lambda props: cls(props))
    _REGISTERED.add(variant)


def _luminance(c: Any) -> Any:
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]


def _lobe(mi: Any, bsdf: Any, si: Any, active: Any) -> tuple:
    """alpha, F0, the diffuse albedo, Kr and the GGX lobe's share of draws of ``bsdf``
    (a MetalRough) at si, as trace.glsl's lobe_of makes them (single scattering)."""
    import drjit as dr

    from .pbr import MIN_ALPHA

    size = bsdf.size
    base = bsdf.base.eval(si, active)
    metal = dr.clip(bsdf.metallic.eval_1(si, active), 0.0, 1.0)
    rough = dr.clip(bsdf.roughness.eval_1(si, active), 0.0, 1.0)
    nv = dr.clip(mi.Frame3f.cos_theta(si.wi), 0.0, 1.0)
    # the split-sum table through its texel centres, sqrt(n.v) across (pbr.glsl's)
    a, b = bsdf.energy.eval(mi.Point2f(dr.sqrt(nv), rough) * ((size - 1) / size) + 0.5 / size)
    albedo = base * (1.0 - (0.04 * a + b)) * (1.0 - metal)
    spec = dr.lerp(mi.Color3f(0.04 * a + b), base * a + b, metal)
    ls, ld = _luminance(spec), _luminance(albedo)
    share = dr.select(ld > 0.0, dr.clip(ls / (ls + ld), 0.1, 1.0), 1.0)
    alpha = dr.maximum(rough * rough, MIN_ALPHA)
    f0 = dr.lerp(mi.Color3f(0.04), base, metal)
    return alpha, f0, albedo, bsdf.kr.eval(si, active), share


def _value_pdf(mi: Any, bsdf: Any, si: Any, wo: Any, active: Any) -> tuple:
    """BRDF x cosine towards wo and the density `MetalRough.sample` draws it with."""
    import drjit as dr

    alpha, f0, albedo, kr, share = _lobe(mi, bsdf, si, active)
    wi = si.wi
    ci, co = mi.Frame3f.cos_theta(wi), mi.Frame3f.cos_theta(wo)
    active = active & (ci > 0.0) & (co > 0.0)
    h = dr.normalize(wi + wo)
    ggx = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, alpha, True)
    f = f0 + (1.0 - f0) * dr.power(1.0 - dr.clip(dr.dot(wi, h), 0.0, 1.0), 5.0)
    g_pdf = ggx.smith_g1(wi, h) * ggx.eval(h) / (4.0 * ci)  # the visible normals' density
    value = kr * (f * (g_pdf * ggx.smith_g1(wo, h)) + albedo * (co / dr.pi))
    pdf = share * g_pdf + (1.0 - share) * co / dr.pi
    return dr.select(active, value, mi.Color3f(0.0)), dr.select(active, pdf, mi.Float(0.0))


def _metal_rough_class(mi: Any) -> type:
    """The plugin's class for Mitsuba's current variant."""
    import drjit as dr

    from .pbr import split_sum_table

    table = np.ascontiguousarray(split_sum_table()[..., :2], np.float32)
    glossy, diffuse = mi.BSDFFlags.GlossyReflection, mi.BSDFFlags.DiffuseReflection

    class MetalRough(mi.BSDF):
        def __init__(self, props: Any) -> None:
            mi.BSDF.__init__(self, props)
            self.base = props.get_texture("base_color")
            self.metallic = props.get_texture("metallic")
            self.roughness = props.get_texture("roughness")
            self.kr = props.get_texture("kr")
            self.size = table.shape[0]
            self.energy = mi.Texture2f(mi.TensorXf(table), filter_mode=dr.FilterMode.Linear,
                                       wrap_mode=dr.WrapMode.Clamp)  # fmt: skip
            self.m_components = [glossy | mi.BSDFFlags.FrontSide,
                                 diffuse | mi.BSDFFlags.FrontSide]  # fmt: skip
            self.m_flags = self.m_components[0] | self.m_components[1]

        def eval(self, ctx: Any, si: Any, wo: Any, active: Any = True) -> Any:
            return _value_pdf(mi, self, si, wo, active)[0]

        def pdf(self, ctx: Any, si: Any, wo: Any, active: Any = True) -> Any:
            return _value_pdf(mi, self, si, wo, active)[1]

        def eval_pdf(self, ctx: Any, si: Any, wo: Any, active: Any = True) -> Any:
            return _value_pdf(mi, self, si, wo, active)

        def sample(self, ctx: Any, si: Any, u1: Any, u2: Any, active: Any = True) -> Any:
            alpha, _, _, _, share = _lobe(mi, self, si, active)
            pick = u1 < share  # the GGX lobe's visible normals, else the cosine lobe
            ggx = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, alpha, True)
            m, _ = ggx.sample(si.wi, u2)
            wo = dr.select(pick, mi.reflect(si.wi, m), mi.warp.square_to_cosine_hemisphere(u2))
            value, pdf = _value_pdf(mi, self, si, wo, active)
            bs = mi.BSDFSample3f()
            bs.wo, bs.pdf, bs.eta = wo, pdf, 1.0
            bs.sampled_type = dr.select(pick, mi.UInt32(+glossy), mi.UInt32(+diffuse))
            bs.sampled_component = dr.select(pick, mi.UInt32(0), mi.UInt32(1))
            ok = active & (pdf > 0.0)
            return bs, dr.select(ok, value / dr.maximum(pdf, 1e-30), mi.Color3f(0.0))

        def to_string(self) -> str:
            return "MetalRough[vkenv's traced metal-rough BRDF]"

    return MetalRough
