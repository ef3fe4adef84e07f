"""Traced rays through glTF's metallic-roughness material (the pbr model's metal-rough
BRDF, shaders/glsl/trace.glsl): known answers in a white furnace, where every path's
light is the BRDF's own directional albedo, and the path tracer's truth for a metal."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers import (
    ROOT,
    TILT_SCALE,
    TILT_TEXEL,
    bent_normals,
    coat_normal_spheres,
    flat_texture,
    halves_plane_glb,
    interior,
    sphere_glb,
)

from vkenv.accuracy.measure import view_rays
from vkenv.images import write_float
from vkenv.materials import Material
from vkenv.pbr import shade, split_sum_table, table_lookup
from vkenv.prepare import prepare
from vkenv.renderer import Renderer
from vkenv.scene import Camera, Environment, RenderSettings, Scene, SceneObject


def furnace(env: str, material: Material, pair: bool, bounces: int, paths: int) -> Scene:
    """One pbr sphere alone (it traces though it sees nothing: its raster is the
    split-sum's) or two side by side (``pair``: each sees the other), in ``env``."""
    if pair:
        objs = tuple(
            SceneObject(shape="sphere", position=(x, 0, 0), scale=0.5, material=material)
            for x in (-0.6, 0.6)
        )
    else:
        objs = (SceneObject(shape="sphere", material=material),)
    return Scene(
        camera=Camera(eye=(0, 0.5, 4 if pair else 3.2), target=(0, 0, 0), fov_y=40.0),
        environment=Environment(source=env),
        objects=objs,
        render=RenderSettings(width=40, height=30, samples=1, reflections="traced",
                              bounces=bounces, trace_samples=paths, accumulate=4),
    )  # fmt: skip


def render_with_aovs(ctx, scene: Scene) -> tuple[np.ndarray, dict]:
    """The traced picture and its AOVs; the first object must trace (a white furnace is
    white and its albedo the split-sum's whether or not rays are traced: the raster's
    pbr model would pass the furnace tests)."""
    with Renderer(replace(scene, render=replace(scene.render, accumulate=1)), context=ctx,
                  float_output=True) as r:  # fmt: skip
        a = r.aovs(("normal", "object"))  # at the pixel centres: no jitter
    with Renderer(scene, context=ctx, float_output=True) as r:
        assert 0 in r.prepared.traced.traced, r.prepared.traced.why
        img = r.render()[..., :3]
    return img, a


def furnace_albedo_inputs(ctx, white, m: Material, roughness: float) -> tuple:
    """One traced sphere of ``m`` alone in light 1 (one bounce, 64 paths x 4): its
    picture, its interior pixels, their n.v and the split-sum table's A, B there at
    ``roughness``."""
    sc = furnace(white, m, False, 1, 64)
    img, a = render_with_aovs(ctx, sc)
    inner = interior(a["object"] == 0)
    n = a["normal"][inner].astype(np.float64)
    nv = np.einsum("pk,pk->p", n, -view_rays(sc)[inner])
    ab = table_lookup(split_sum_table(), nv, np.full_like(nv, roughness))
    return img, inner, nv, ab


@pytest.mark.parametrize("metallic", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("roughness", [0.0, 0.5, 1.0])
def test_a_white_pbr_pair_in_a_white_furnace_stays_white(ctx, white, metallic, roughness):
    """Two white pbr spheres (multiple scattering on) seeing each other in light 1: every
    path carries 1 whatever it meets, so the pictures' mean is 1 (measured within 2.3e-3
    at 256 paths, metallic 0 / 0.5 / 1, roughness 0 / 0.5 / 1) and no pixel strays beyond
    the paths' noise (measured 4.3%). A lobe
    choice whose density forgot its share, a diffuse lobe not weighted by what the
    specular leaves, or energy lost between bounces moves the mean by percents."""
    m = Material(model="pbr", base_colour=(1, 1, 1), metallic=metallic, roughness=roughness)
    img, a = render_with_aovs(ctx, furnace(white, m, True, 2, 64))
    inner = interior(a["object"] >= 0)
    v = img[inner]
    assert abs(v.mean() - 1) < 4e-3, (v.mean(), metallic, roughness)
    assert np.abs(v - 1).max() < 0.08, (v.min(), v.max())


@pytest.mark.parametrize("metallic", [0.0, 1.0])
@pytest.mark.parametrize("roughness", [0.2, 0.6, 1.0])
@pytest.mark.parametrize("multiscatter", [False, True])
def test_a_traced_pbr_sphere_in_a_white_furnace_is_its_directional_albedo(
    ctx, white, metallic, roughness, multiscatter
):
    """One coloured pbr sphere in light 1: each pixel is the BRDF's directional albedo at
    its n.v — the split-sum table's F0 A + B per channel (Schlick's Fresnel from the base
    colour for a metal, 0.04 for a dielectric), the dielectric's base colour times what
    its specular leaves, and the multiple scattering's energy: `vkenv.pbr.shade` with
    light 1 from every direction (measured: the mean within 0.16% per channel, interior
    pixels within 4.7%). Fresnel read at n.v instead of v.h, a cosine lobe left
    unweighted or the table's axes swapped move it by more."""
    base = (0.9, 0.5, 0.2)
    m = Material(model="pbr", base_colour=base, metallic=metallic, roughness=roughness,
                 multiscatter=multiscatter)  # fmt: skip
    img, inner, nv, ab = furnace_albedo_inputs(ctx, white, m, roughness)
    ones = np.ones((len(nv), 3))
    want = shade(np.broadcast_to(base, ones.shape), metallic, ab, ones, ones, multiscatter)
    got = img[inner]
    bias = (got - want).sum(0) / want.sum(0)
    assert np.abs(bias).max() < 0.006, bias
    assert np.abs(got / want - 1).max() < 0.06, np.abs(got / want - 1).max()


@pytest.mark.parametrize("coat", [(1.0, 0.0), (0.8, 0.5), (0.5, 1.0)])
def test_a_traced_coat_in_a_white_furnace_is_the_layerings_albedo(ctx, white, coat):
    """A white metal (multiple scattering on: albedo 1) under a clear coat of strength f
    and roughness r, in light 1: each pixel is 1 - f F(n.v) + f (0.04 A + B)(n.v, r), the
    base dimmed by the coat's Fresnel and the coat's own GGX lobe's albedo (the split-sum
    table's) added — the raster's formula (tests/test_clearcoat.py), here the expectation
    of the paths (measured: the mean within 0.03%, interior pixels within 1.6%). A base
    not dimmed (2.7-5.3% bright), the coat's Fresnel from the base's F0, or a lobe choice
    whose density forgot the coat's share move the mean by percents."""
    f, rough = coat
    m = Material(model="clearcoat", base_colour=(1, 1, 1), metallic=1.0, roughness=0.3,
                 clearcoat=f, clearcoat_roughness=rough)  # fmt: skip
    img, inner, nv, ab = furnace_albedo_inputs(ctx, white, m, rough)
    want = 1 - f * (0.04 + 0.96 * (1 - nv) ** 5) + f * (0.04 * ab[:, 0] + ab[:, 1])
    got = img[inner].astype(np.float64)
    bias = (got - want[:, None]).sum(0) / want.sum()
    assert np.abs(bias).max() < 0.002, bias
    assert np.abs(got / want[:, None] - 1).max() < 0.04, np.abs(got / want[:, None] - 1).max()


@pytest.fixture(scope="module")
def speck(tmp_path_factory):
    """A dim environment (0.05) with one bright texel (2000) on the +z face, the side
    the camera looks from: a mirror sphere shows it as a speck smaller than a pixel that
    holds most of the picture's light."""
    d = tmp_path_factory.mktemp("speck")
    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        face = np.full((32, 32, 3), 0.05, np.float32)
        if name == "pz":
            face[13:15, 19:21] = 2000.0
        write_float(d / f"{name}.exr", face)
    return str(d / "{face}.exr")


@pytest.mark.parametrize("stage", ["compute", "fragment"])
def test_a_ray_cast_spheres_paths_spread_over_the_pixel(ctx, speck, stage):
    """A ray-cast mirror-metal sphere (render.spheres = analytic) with a speck of light
    smaller than a pixel in it: 64 paths in one pass must see the pixel as 64 passes of
    one path each (the passes' jitter spreads those) do, each path met by the eye's ray
    through its own point. When every path of a pass started from the pixel's centre
    (the sphere had no moves), the pass point-sampled the speck: 64 x 1 and 1 x 64 were
    far apart, and 64 x 16 was 5% dark against the path tracer on a mirror gold sphere
    in the studio (measured 0.2% apart here, over the sphere, after)."""
    m = Material(model="pbr", base_colour=(0.9, 0.9, 0.9), metallic=1.0, roughness=0.0)

    def picture(paths: int, passes: int) -> np.ndarray:
        sc = Scene(
            camera=Camera(eye=(0, 0, 3.2), target=(0, 0, 0), fov_y=40.0),
            environment=Environment(source=speck, background=False),
            objects=(SceneObject(shape="sphere", material=m),),
            render=RenderSettings(width=32, height=32, samples=1, spheres="analytic",
                                  reflections="traced", bounces=1, trace_samples=paths,
                                  accumulate=passes, trace_stage=stage),
        )  # fmt: skip
        with Renderer(sc, context=ctx, float_output=True) as r:
            assert 0 in r.prepared.traced.traced, r.prepared.traced.why
            return r.render()[..., :3].astype(np.float64)

    one_pass, passes = picture(256, 1), picture(1, 256)
    total = passes.sum()
    assert abs(one_pass.sum() / total - 1) < 0.03, (one_pass.sum(), total)
    assert np.abs(one_pass - passes).sum() / total < 0.1, np.abs(one_pass - passes).sum() / total


def test_a_ray_cast_spheres_silhouette_pixels_hold_its_light_alone(ctx, tmp_path):
    """Light only from the +z face, behind the camera: a mirror-metal sphere shows it in
    the middle, never at its rim, whose reflections graze away from the eye. A pixel the
    silhouette crosses (4x MSAA coverage between 0 and 1) is the mean over its paths that
    meet the sphere, weighed by the coverage: the paths through its uncovered part are
    not the sphere's (measured: no rim pixel over 1e-5 of the light, where the middle is
    2.75). Counted, they took the sphere's point nearest the eye and lit the rim."""
    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        face = np.full((16, 16, 3), 1.0 if name == "pz" else 0.0, np.float32)
        write_float(tmp_path / f"{name}.exr", face)
    m = Material(model="pbr", base_colour=(0.9, 0.9, 0.9), metallic=1.0, roughness=0.0)
    sc = Scene(
        camera=Camera(eye=(0, 0, 3.2), target=(0, 0, 0), fov_y=40.0),
        environment=Environment(source=str(tmp_path / "{face}.exr"), background=False),
        objects=(SceneObject(shape="sphere", material=m),),
        render=RenderSettings(width=32, height=32, samples=4, spheres="analytic",
                              reflections="traced", bounces=1, trace_samples=16),
    )  # fmt: skip
    with Renderer(sc, context=ctx, float_output=True) as r:
        img = r.render()
    cover = img[..., 3]
    rim = (cover > 0) & (cover < 1)
    assert rim.sum() > 40, rim.sum()
    assert (img[rim, :3].sum(-1) / cover[rim]).max() < 1e-3
    assert img[cover == 1, :3].sum(-1).max() > 2.0


def test_the_shipped_gltf_scene_traces_with_its_textures():
    """The shipped glTF scene traced: its textured materials are planned with their
    texture coordinates and texels in the maps' buffer (counted in the scene's bytes);
    without the maps (material.maps = false) none is uploaded."""
    from vkenv import load_scene
    from vkenv.trace import trace_bytes

    sc = load_scene(ROOT / "assets" / "scenes" / "gltf.toml")
    sc = replace(sc, render=replace(sc.render, reflections="traced", bounces=2))
    p = prepare(sc)
    assert p.traced.traced and p.trace.energy.shape == (32 * 32, 4)
    assert len(p.trace.maps) > 0
    plain = tuple(replace(o, material=replace(o.material, maps=False)) for o in sc.objects)
    q = prepare(replace(sc, objects=plain))
    assert len(q.trace.maps) == 0
    grown = trace_bytes(p.trace, p.traced.hittable, "bvh") - trace_bytes(
        q.trace, q.traced.hittable, "bvh"
    )
    assert grown == 16 * len(p.trace.maps) - 16, grown


def test_a_traced_metal_matches_the_path_tracers_principled_metal(ctx):
    """A gold pbr metal (roughness 0.3, single scattering) beside a rough red one, under
    the sky, traced, against Mitsuba's principled BSDF with metallic 1 (the same lobe:
    GGX with separable Smith masking, Schlick's Fresnel from the base colour): the mean
    of the gold sphere's pixels within 2.5% of the truth's (measured -1.4%), its error
    within the noise of both (measured 3.3% against the truth's own 2.3%)."""
    from vkenv.truth import path_trace

    gold = Material(model="pbr", base_colour="gold", metallic=1.0, roughness=0.3,
                    multiscatter=False)  # fmt: skip
    red = Material(model="pbr", base_colour=(0.8, 0.1, 0.05), metallic=1.0, roughness=0.5,
                   multiscatter=False)  # fmt: skip
    sc = Scene(
        camera=Camera(eye=(0, 0.4, 3.6), target=(0, 0, 0), fov_y=40.0),
        environment=Environment(source="sky", size=64),
        objects=(SceneObject(shape="sphere", position=(-0.6, 0, 0), scale=0.55, material=gold),
                 SceneObject(shape="sphere", position=(0.6, 0, 0), scale=0.55, material=red)),
        render=RenderSettings(width=48, height=36, samples=1, reflections="traced", bounces=2,
                              trace_samples=64, accumulate=4),
    )  # fmt: skip
    img, a = render_with_aovs(ctx, sc)
    truth = path_trace(sc, samples=512)[..., :3]
    mine = interior(a["object"] == 0)
    bias = (img - truth)[mine].sum() / truth[mine].sum()
    err = np.abs(img - truth)[mine].sum() / truth[mine].sum()
    assert abs(bias) < 0.025 and err < 0.06, (bias, err)


def _two_spheres(ctx, name: str, traversal: str, tmp_path, rotation=(0, 0, 0), paths=16,
                 mirror="sphere"):  # fmt: skip
    """glTF sphere ``name`` (turned by ``rotation``) on the left, a mirror showing it on
    the right (``mirror`` "floor": a mirror slab under it instead), traced in the sky by
    ``paths`` a pixel: (picture, object ids)."""
    from vkenv import scene_from_dict

    under = mirror == "floor"
    shows = (
        {"shape": "cube", "position": [0, -0.62, 0], "scale": [1.6, 0.05, 1.6]}
        if under else {"shape": "sphere", "position": [0.8, 0, 0.2], "scale": 0.5}
    )  # fmt: skip
    sc = scene_from_dict(
        {
            "camera": {"eye": [0.4, 0.5, 4], "target": [0.4, 0, 0], "fov_y": 40}
            if not under else {"eye": [0, 0.4, 3.2], "target": [0, -0.3, 0], "fov_y": 40},
            "environment": {"source": "sky", "size": 64},
            "render": {"width": 48, "height": 36, "samples": 1, "reflections": "traced",
                       "bounces": 2, "trace_samples": paths, "traversal": traversal},
            "objects": [{"mesh": name, "position": [0 if under else -0.6, 0, 0],
                         "scale": 0.55, "rotation": list(rotation)},
                        {**shows, "material": {"model": "mirror"}}],
        },
        base_dir=tmp_path,
    )  # fmt: skip
    with Renderer(sc, context=ctx, float_output=True) as r:
        assert 0 in r.prepared.traced.traced, r.prepared.traced.why
        img = r.render()[..., :3]
        obj = r.aovs(("object",))["object"]
    return img, obj


@pytest.mark.parametrize("traversal", ["bvh", "ray-query"])
def test_traced_textures_read_as_the_factors_they_stand_for(ctx, tmp_path, traversal):
    """A glTF sphere whose base colour texture is sRGB (200, 120, 60) and whose
    metallic-roughness texture holds distinct channels (R 255, which glTF leaves unread;
    G roughness 0.4; B metallic 0.6), beside a mirror that shows it: traced, its pixels
    and its reflection in the mirror (a hit) render as the same sphere with plain factors
    (base colour the texture's sRGB decoded, roughness 0.4, metallic 0.6) — measured mean
    difference 0 within float rounding. Metalness read from R (1.0), the linear texture
    decoded as sRGB (0.133, 0.319) or the base colour left undecoded move it by 10% and
    more."""
    from vkenv.colour import srgb_to_linear

    if traversal == "ray-query" and not ctx.info.ray_query:
        pytest.skip("the device has no ray queries")
    g, b = round(0.4 * 255), round(0.6 * 255)
    sphere_glb(
        tmp_path / "tex.glb", flat_texture((200, 120, 60, 255)), flat_texture((255, g, b, 255))
    )
    base = [float(c) for c in srgb_to_linear(np.array([200, 120, 60]) / 255.0)]
    sphere_glb(tmp_path / "plain.glb", factors={"baseColorFactor": [*base, 1.0],
                "roughnessFactor": g / 255, "metallicFactor": b / 255})  # fmt: skip
    names = ("tex.glb", "plain.glb")
    (tex, obj), (plain, _) = (_two_spheres(ctx, n, traversal, tmp_path) for n in names)
    for k in (0, 1):  # the sphere itself, the mirror showing it
        m = interior(obj == k)
        diff = np.abs(tex - plain)[m].sum() / plain[m].sum()
        assert diff < 2e-3, (k, diff)


@pytest.mark.parametrize("traversal", ["bvh", "ray-query"])
def test_a_traced_normal_map_bends_as_the_normals_it_stands_for(ctx, tmp_path, traversal):
    """A glTF mirror-metal sphere, turned, whose normal map is one texel tilted along its
    tangent and bitangent at scale 0.8, above a mirror slab that shows it: traced, its
    pixels (the first surface) and its reflection in the slab (a hit) render as the same
    sphere with its normals bent that way and no map — measured 0.14% and 0.08% apart
    (the bend taken before or after the normals' interpolation), against 29% and 41% with
    the map unread. One path a pixel, from its centre: paths spread over the pixel move
    the centre's normal along its derivatives, the smooth one's (then bent) or the bent
    one's, which agree to first order only (1.4% apart at 16 paths)."""
    from vkenv import geometry

    if traversal == "ray-query" and not ctx.info.ray_query:
        pytest.skip("the device has no ray queries")
    factors = {"baseColorFactor": [0.9, 0.6, 0.3, 1.0], "roughnessFactor": 0.2,
               "metallicFactor": 1.0}  # fmt: skip
    texel = flat_texture((*TILT_TEXEL, 255))
    sphere_glb(tmp_path / "bumped.glb", factors=factors, normal_texture=texel,
                normal_scale=TILT_SCALE)  # fmt: skip
    bent = bent_normals(geometry.sphere(48, 24).normals)
    sphere_glb(tmp_path / "bent.glb", factors=factors, normals=bent)
    sphere_glb(tmp_path / "smooth.glb", factors=factors)
    sphere_glb(tmp_path / "dark.glb", factors={**factors, "baseColorFactor": [0, 0, 0, 1]})
    turn = (20, 50, -15)
    (bumped, obj), (want, _), (smooth, _), (dark, _) = (
        _two_spheres(ctx, n, traversal, tmp_path, turn, paths=1, mirror="floor")
        for n in ("bumped.glb", "bent.glb", "smooth.glb", "dark.glb")
    )
    # the sphere's pixels, and the mirror's that show it (a black sphere changes them)
    shows = np.abs(dark - want).sum(-1) > 0.02
    for k, m in ((0, interior(obj == 0)), (1, interior(obj == 1) & shows)):
        diff = np.abs(bumped - want)[m].sum() / want[m].sum()
        unread = np.abs(smooth - want)[m].sum() / want[m].sum()
        assert diff < 0.01 < 0.1 < unread, (k, diff, unread)


def test_traced_coat_textures_read_as_the_factors_they_stand_for(ctx, tmp_path):
    """A coated glTF sphere whose coat texture's R holds 0.6 and its coat roughness
    texture's G 0.3 (the other channels 0 and 1), above a mirror slab that shows it:
    traced, its pixels and its reflection in the mirror (a hit) render as the same coat
    with plain factors 0.6 and 0.3 (measured: within float rounding); the strength read
    from G or the roughness from R moves them by percents."""
    r, g = round(0.6 * 255), round(0.3 * 255)
    factors = {"baseColorFactor": [0.2, 0.3, 0.8, 1.0], "roughnessFactor": 0.6,
               "metallicFactor": 0.0}  # fmt: skip
    tex = {"clearcoatFactor": 1.0, "clearcoatRoughnessFactor": 1.0,
           "clearcoatTexture": flat_texture((r, 0, 220, 255)),
           "clearcoatRoughnessTexture": flat_texture((255, g, 10, 255))}  # fmt: skip
    sphere_glb(tmp_path / "tex.glb", factors=factors, coat=tex)
    plain = {"clearcoatFactor": r / 255, "clearcoatRoughnessFactor": g / 255}
    sphere_glb(tmp_path / "plain.glb", factors=factors, coat=plain)
    swapped = {"clearcoatFactor": 0.0, "clearcoatRoughnessFactor": 1.0}
    sphere_glb(tmp_path / "swapped.glb", factors=factors, coat=swapped)
    (tex, obj), (plain, _), (swapped, _) = (
        _two_spheres(ctx, n, "auto", tmp_path, mirror="floor")
        for n in ("tex.glb", "plain.glb", "swapped.glb")
    )
    # the mirror's pixels where the coat shows (a coat read wrong moves them)
    shows = np.abs(swapped - plain).sum(-1) > 0.02 * plain.sum(-1)
    for k, m in ((0, interior(obj == 0)), (1, interior(obj == 1) & shows)):
        assert m.sum() > 20, k
        diff = np.abs(tex - plain)[m].sum() / plain[m].sum()
        other = np.abs(swapped - plain)[m].sum() / plain[m].sum()
        assert diff < 2e-3 < 0.02 < other, (k, diff, other)


def test_a_traced_coat_normal_map_bends_the_coat_as_its_normals(ctx, tmp_path):
    """A coated glTF sphere, turned, whose normal map and coat normal map are the same
    tilted texel, above a mirror slab that shows it: traced from its pixels' centres, it
    and its reflection render as the same coated sphere with its normals bent that way and
    no maps (measured: 0.23% and 0.005% apart); with the coat's map left out, the coat
    stays on the smooth normal: 11% and 0.86% off (18% and 2.7% while a coat turned from
    the viewer was bent back to it, which lit more of the difference)."""
    turn = (20, 50, -15)
    (bumped, obj), (base_only, _), (want, _) = (
        _two_spheres(ctx, n, "auto", tmp_path, turn, paths=1, mirror="floor")
        for n in coat_normal_spheres(tmp_path)
    )
    # (the sphere, the slab): at most this far from the bent normals, at least this far
    # with the coat on the smooth normal (the slab shows the sphere in part of its pixels)
    for k, near, far in ((0, 0.005, 0.05), (1, 0.001, 0.005)):
        m = interior(obj == k) & (np.abs(want).sum(-1) > 0.02)
        diff = np.abs(bumped - want)[m].sum() / want[m].sum()
        smooth = np.abs(base_only - want)[m].sum() / want[m].sum()
        assert diff < near < far < smooth, (k, diff, smooth)


def test_a_traced_texture_is_read_at_its_uv_as_the_raster_reads_it(ctx, tmp_path):
    """A mirror metal (roughness 0) plane in a white sky shows its base colour head-on;
    its texture is two halves (sRGB 128 red | 128 green) and a speck far behind the camera
    makes it trace: traced (the first surface's texture coordinate from the ray through
    the pixel's centre) it shows linear 0.216 red on the left and green on the right, as
    the raster does."""
    from vkenv import scene_from_dict

    halves_plane_glb(tmp_path / "plane.glb")
    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        write_float(tmp_path / f"{name}.exr", np.full((8, 8, 3), 1.0, np.float32))
    want = ((128 / 255 + 0.055) / 1.055) ** 2.4
    for how in ("maps", "traced"):
        sc = scene_from_dict(
            {
                "camera": {"eye": [0, 0, 40], "target": [0, 0, 0], "fov_y": 2.0},
                "environment": {"source": str(tmp_path / "{face}.exr"), "background": False},
                "render": {"width": 64, "height": 64, "samples": 1, "reflections": how,
                           "bounces": 1 if how == "traced" else 0, "trace_samples": 4},
                "objects": [{"mesh": "plane.glb"},
                            {"shape": "sphere", "position": [0, 0, 80], "scale": 0.01}],
            },
            base_dir=tmp_path,
        )  # fmt: skip
        with Renderer(sc, context=ctx, float_output=True) as r:
            assert (0 in r.prepared.traced.traced) == (how == "traced"), how  # as above
            img = r.render()[..., :3]
        left, right = img[20:44, 6:18], img[20:44, 46:58]
        np.testing.assert_allclose(left.mean((0, 1)), [want, 0, 0], atol=3e-3, err_msg=how)
        np.testing.assert_allclose(right.mean((0, 1)), [0, want, 0], atol=3e-3, err_msg=how)


@pytest.mark.slow
def test_the_shipped_gltf_model_renders_traced_from_the_command_line(tmp_path):
    """`vkenv render showcase.glb --reflections traced`: the file has no bounces, so the
    command line traces two; a picture under the validation layer, its textured objects
    traced (the plan says so)."""
    from helpers import run_vkenv

    out = tmp_path / "traced.png"
    model = ROOT / "assets" / "models" / "showcase.glb"
    res = run_vkenv("render", str(model), "--reflections", "traced", "--size", "64x48",
                    "--trace-samples", "2", "-o", str(out))  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert out.stat().st_size > 0
    plan = run_vkenv("plan", str(model), "--reflections", "traced")
    assert plan.returncode == 0, plan.stderr
    assert "2 bounce(s)" in plan.stdout, plan.stdout
