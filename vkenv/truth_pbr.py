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
(`vkenv.pbr.split_sum_table`, bilinear as the shader reads it); under a clear coat
(the clearcoat model) all of that times 1 - c F(n_c.v), plus the coat's own GGX lobe (F0
0.04, Schlick's Fresnel at v.h, its roughness and normal) times c. Each lobe takes its
own normal: the normal map's bent one for the base, the coat's own map's or the smooth
normal for the coat, bent inside the plugin (a ``normalmap`` wrapper would bend both).
Against it, what is left is sampling, not a difference of model. Python plugins are slow
in ``scalar_rgb`` (about 50 us a sample); ``VKENV_TRUTH_VARIANT=llvm_ad_rgb``
(`vkenv.truth`) runs it 100x faster.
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


def own_bsdf(material: Any, mesh: Any = None, coat: tuple = ()) -> dict:
    """The metal-rough BRDF of ``material`` as traced rays shade it (``vkenv_metal_rough``,
    `register`), single scattering, with ``mesh``'s textures and normal map; ``coat``: a
    clear coat's strength, roughness and normal map's scale, read with the mesh's coat
    textures (``clearcoat`` R, ``clearcoat_roughness`` G, ``clearcoat_normal``)."""
    base, metallic, roughness, maps, surface = _factors(material, mesh)
    kr = {"type": "rgb", "value": [float(c) for c in material.kr]}
    bsdf = {"type": PLUGIN, "base_color": base, "metallic": metallic, "roughness": roughness,
            "kr": kr}  # fmt: skip
    if "normal" in maps:
        bsdf["normalmap"] = _normal_texture(maps["normal"], surface.normal_scale)
    if coat:
        strength, rough, scale = coat
        bsdf["coat"] = _channel(maps.get("clearcoat"), 0, strength)
        bsdf["coat_roughness"] = _channel(maps.get("clearcoat_roughness"), 1, rough)
        if "clearcoat_normal" in maps:
            bsdf["coat_normalmap"] = _normal_texture(maps["clearcoat_normal"], scale)
    return bsdf


def _channel(texture: Any, channel: int, factor: float) -> Any:
    """Channel ``channel`` of a linear texture times ``factor`` (the factor alone where
    there is no texture), as a Mitsuba texture."""
    if texture is None:
        return float(factor)
    return _bitmap(texture.texels[..., channel : channel + 1] / 255.0 * factor)


def _normal_texture(texture: Any, scale: float) -> dict:
    """A normal map's unit normals (xy times ``scale``) stored as (n + 1) / 2."""
    n = texture.texels[..., :3] / 255.0 * 2 - 1
    n[..., :2] *= scale
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    return _bitmap((n + 1) / 2)


def _normal_mapped(bsdf: dict, maps: dict, surface: Any) -> dict:
    """``bsdf`` under the surface's normal map, where it has one."""
    if "normal" in maps:
        wrapped = _normal_texture(maps["normal"], surface.normal_scale)
        bsdf = {"type": "normalmap", "normalmap": wrapped, "bsdf": bsdf}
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


def _frame(mi: Any, normalmap: Any, si: Any, active: Any) -> Any:
    """The shading frame a normal map (stored as (n + 1) / 2) bends the smooth one to, in
    the smooth frame's own coordinates (tangent, bitangent, normal: glTF's tangent space);
    the smooth frame where there is no map."""
    import drjit as dr

    if normalmap is None:
        return mi.Frame3f(mi.Vector3f(0.0, 0.0, 1.0))
    return mi.Frame3f(dr.normalize(mi.Vector3f(normalmap.eval(si, active)) * 2.0 - 1.0))


def _state(mi: Any, bsdf: Any, si: Any, active: Any) -> dict:
    """What the BRDF of ``bsdf`` (a MetalRough) is at si, as trace.glsl's lobe_of makes it
    (single scattering): each lobe's frame and the view in it, alpha, F0, the diffuse
    albedo, Kr, the GGX lobe's share of the base's draws; where it has a coat, the coat's
    frame and view, strength, alpha, dimming and share of all draws."""
    import drjit as dr

    from .pbr import MIN_ALPHA

    size = bsdf.size

    def energy(nv: Any, rough: Any) -> Any:  # the split-sum table, sqrt(n.v) across
        return bsdf.energy.eval(mi.Point2f(dr.sqrt(nv), rough) * ((size - 1) / size) + 0.5 / size)

    frame = _frame(mi, bsdf.normalmap, si, active)
    wi = frame.to_local(si.wi)
    base = bsdf.base.eval(si, active)
    metal = dr.clip(bsdf.metallic.eval_1(si, active), 0.0, 1.0)
    rough = dr.clip(bsdf.roughness.eval_1(si, active), 0.0, 1.0)
    a, b = energy(dr.clip(mi.Frame3f.cos_theta(wi), 0.0, 1.0), rough)
    albedo = base * (1.0 - (0.04 * a + b)) * (1.0 - metal)
    spec = dr.lerp(mi.Color3f(0.04 * a + b), base * a + b, metal)
    ls, ld = _luminance(spec), _luminance(albedo)
    s = {"frame": frame, "wi": wi, "alpha": dr.maximum(rough * rough, MIN_ALPHA),
         "f0": dr.lerp(mi.Color3f(0.04), base, metal), "albedo": albedo,
         "kr": bsdf.kr.eval(si, active),
         "share": dr.select(ld > 0.0, dr.clip(ls / (ls + ld), 0.1, 1.0), 1.0)}  # fmt: skip
    if not bsdf.coated:
        return s
    coat = dr.clip(bsdf.coat.eval_1(si, active), 0.0, 1.0)
    coat_rough = dr.clip(bsdf.coat_roughness.eval_1(si, active), 0.0, 1.0)
    s["coat_frame"] = _frame(mi, bsdf.coat_normalmap, si, active)
    s["coat_wi"] = s["coat_frame"].to_local(si.wi)
    nv = dr.clip(mi.Frame3f.cos_theta(s["coat_wi"]), 0.0, 1.0)
    ca, cb = energy(nv, coat_rough)
    s["coat"], s["coat_alpha"] = coat, dr.maximum(coat_rough * coat_rough, MIN_ALPHA)
    s["coat_dim"] = 1.0 - coat * (0.04 + 0.96 * dr.power(1.0 - nv, 5.0))
    lc, rest = coat * (0.04 * ca + cb), s["coat_dim"] * (ls + ld)
    # (every division safe: the scalar variant evaluates both sides of a select)
    share = dr.select(rest > 0.0, dr.clip(lc / dr.maximum(lc + rest, 1e-30), 0.1, 0.9), 1.0)
    s["coat_share"] = dr.select(coat > 0.0, share, 0.0)
    return s


def _ggx_lobe(mi: Any, alpha: Any, wi: Any, wo: Any, wo_world: Any, active: Any) -> tuple:
    """A GGX lobe in its own frame (wi, wo; wo_world the smooth frame's, which must lie on
    the same side, as Mitsuba's normal map demands): Schlick's weight (1 - v.h)^5, the
    visible normals' density G1(v) D / (4 n.v) and G1(l); 0 where either lies below."""
    import drjit as dr

    ci, co = mi.Frame3f.cos_theta(wi), mi.Frame3f.cos_theta(wo)
    ok = active & (ci > 0.0) & (co > 0.0) & (mi.Frame3f.cos_theta(wo_world) * co > 0.0)
    h = dr.normalize(wi + wo)
    ggx = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, alpha, True)
    weight = dr.power(1.0 - dr.clip(dr.dot(wi, h), 0.0, 1.0), 5.0)
    density = ggx.smith_g1(wi, h) * ggx.eval(h) / (4.0 * ci)
    return ok, weight, dr.select(ok, density, 0.0), ggx.smith_g1(wo, h), co


def _value_pdf(mi: Any, bsdf: Any, si: Any, wo: Any, active: Any, s: Any = None) -> tuple:
    """BRDF x cosine towards wo and the density `MetalRough.sample` draws it with (``s``:
    `_state` at si, where it is made already)."""
    import drjit as dr

    s = _state(mi, bsdf, si, active) if s is None else s
    ok, schlick, g_pdf, g1, co = _ggx_lobe(mi, s["alpha"], s["wi"], s["frame"].to_local(wo),
                                          wo, active)  # fmt: skip
    f = s["f0"] + (1.0 - s["f0"]) * schlick
    value = dr.select(ok, f * (g_pdf * g1) + s["albedo"] * (co / dr.pi), mi.Color3f(0.0))
    pdf = dr.select(ok, s["share"] * g_pdf + (1.0 - s["share"]) * co / dr.pi, 0.0)
    if not bsdf.coated:
        return s["kr"] * value, pdf
    coat_wo = s["coat_frame"].to_local(wo)
    ok_c, schlick_c, c_pdf, g1_c, _ = _ggx_lobe(mi, s["coat_alpha"], s["coat_wi"], coat_wo, wo,
                                                active)  # fmt: skip
    coat = dr.select(ok_c, s["coat"] * (0.04 + 0.96 * schlick_c) * c_pdf * g1_c, 0.0)
    value = s["kr"] * (value * s["coat_dim"] + coat)
    pdf = s["coat_share"] * c_pdf + (1.0 - s["coat_share"]) * pdf
    return value, pdf


def _sample(mi: Any, s: dict, u1: Any, u2: Any, coated: bool) -> tuple:
    """A direction drawn from `_state` ``s`` as trace.glsl's sample_lobe draws (the coat's
    lobe by its share, where it has a coat, else the base's GGX lobe by its share, else
    its cosine lobe), with the lobe it took."""
    import drjit as dr

    ggx = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, s["alpha"], True)
    rest = u1
    if coated:
        rest = (u1 - s["coat_share"]) / dr.maximum(1.0 - s["coat_share"], 1e-30)
        rest = dr.clip(rest, 0.0, 0.99999994)
    glossy = rest < s["share"]
    base = dr.select(glossy, mi.reflect(s["wi"], ggx.sample(s["wi"], u2)[0]),
                     mi.warp.square_to_cosine_hemisphere(u2))  # fmt: skip
    wo = s["frame"].to_world(base)
    lobe = dr.select(glossy, mi.UInt32(0), mi.UInt32(1))
    if not coated:
        return wo, lobe
    on_coat = u1 < s["coat_share"]
    coat_ggx = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, s["coat_alpha"], True)
    coat_wo = s["coat_frame"].to_world(
        mi.reflect(s["coat_wi"], coat_ggx.sample(s["coat_wi"], u2)[0])
    )
    return dr.select(on_coat, coat_wo, wo), dr.select(on_coat, mi.UInt32(2), lobe)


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
            self.coated = "coat" in props  # no coat: none of its work
            self.coat = props.get_texture("coat", 0.0)
            self.coat_roughness = props.get_texture("coat_roughness", 0.0)
            self.normalmap = props.get_texture("normalmap") if "normalmap" in props else None
            self.coat_normalmap = (
                props.get_texture("coat_normalmap") if "coat_normalmap" in props else None
            )
            self.size = table.shape[0]
            self.energy = mi.Texture2f(mi.TensorXf(table), filter_mode=dr.FilterMode.Linear,
                                       wrap_mode=dr.WrapMode.Clamp)  # fmt: skip
            self.m_components = [glossy | mi.BSDFFlags.FrontSide,
                                 diffuse | mi.BSDFFlags.FrontSide,
                                 glossy | mi.BSDFFlags.FrontSide]  # fmt: skip
            self.m_flags = self.m_components[0] | self.m_components[1] | self.m_components[2]

        def eval(self, ctx: Any, si: Any, wo: Any, active: Any = True) -> Any:
            return _value_pdf(mi, self, si, wo, active)[0]

        def pdf(self, ctx: Any, si: Any, wo: Any, active: Any = True) -> Any:
            return _value_pdf(mi, self, si, wo, active)[1]

        def eval_pdf(self, ctx: Any, si: Any, wo: Any, active: Any = True) -> Any:
            return _value_pdf(mi, self, si, wo, active)

        def sample(self, ctx: Any, si: Any, u1: Any, u2: Any, active: Any = True) -> Any:
            s = _state(mi, self, si, active)
            wo, lobe = _sample(mi, s, u1, u2, self.coated)
            value, pdf = _value_pdf(mi, self, si, wo, active, s)
            bs = mi.BSDFSample3f()
            bs.wo, bs.pdf, bs.eta = wo, pdf, 1.0
            bs.sampled_type = dr.select(lobe == 1, mi.UInt32(+diffuse), mi.UInt32(+glossy))
            bs.sampled_component = lobe
            ok = active & (pdf > 0.0)
            return bs, dr.select(ok, value / dr.maximum(pdf, 1e-30), mi.Color3f(0.0))

        def to_string(self) -> str:
            return "MetalRough[vkenv's traced metal-rough BRDF]"

    return MetalRough
