"""The glTF metallic-roughness material (pbr): its split-sum table against the lobe's
quadrature, the white furnace at every roughness and metalness, the shader against its
CPU reference, Fresnel at grazing angles, textures read as glTF says."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vkenv import pbr
from vkenv.scenefile import scene_from_dict

ROUGHNESS = np.linspace(0.0, 1.0, 11)
METALLIC = (0.0, 0.5, 1.0)


def constant_faces(n: int, value: float) -> np.ndarray:
    return np.full((6, n, n, 3), value, np.float64)


@pytest.mark.slow
def test_the_split_sum_table_is_the_lobes_albedo():
    """A + B (the albedo of the GGX lobe with F = 1) by visible-normal sampling against
    the full BRDF's quadrature in a white furnace (vkenv.ggx.brdf_cpu), over n.v and
    roughness 0.3..1 where the quadrature's grid resolves the lobe: within 2e-3. The
    table's bilinear read against the terms sampled at 8x the samples over the whole
    range (roughness 0..1 by 0.025, n.v 0.02..1): within 1% (its worst is at roughness
    0.05 and n.v 0.02, between rows that change fastest)."""
    from vkenv.ggx import brdf_cpu

    nv = np.linspace(0.1, 1.0, 10)
    v = np.stack([np.sqrt(1 - nv**2), np.zeros_like(nv), nv], 1)
    n = np.tile([0.0, 0.0, 1.0], (len(nv), 1))
    faces = np.ones((6, 16, 16, 3))
    for r in np.linspace(0.3, 1.0, 8):
        albedo = brdf_cpu(faces, n, v, float(r), grid=256)[:, 0]
        got = pbr.split_sum(nv, float(r), samples=4096).sum(1)
        assert np.abs(got - albedo).max() < 2e-3, (r, got, albedo)
    table = pbr.split_sum_table()
    nv = np.linspace(0.02, 1.0, 50)
    for r in np.linspace(0.0, 1.0, 41):
        fine = pbr.split_sum(nv, float(r), samples=8192)
        got = pbr.table_lookup(table, nv, np.full_like(nv, r))
        assert np.abs(got - fine).max() < 0.01, r


def test_a_mirror_lobe_is_schlicks_fresnel():
    """At roughness 0 the lobe keeps all its energy (A + B = 1) and F0 A + B is Schlick's
    Fresnel, F0 + (1 - F0)(1 - n.v)^5."""
    nv = np.linspace(0.02, 1.0, 50)
    ab = pbr.split_sum(nv, 0.0)
    np.testing.assert_allclose(ab.sum(1), 1.0, atol=1e-3)
    np.testing.assert_allclose(0.04 * ab[:, 0] + ab[:, 1], 0.04 + 0.96 * (1 - nv) ** 5, atol=2e-3)


def test_the_white_furnace_holds_on_the_cpu_at_every_roughness_and_metalness():
    ab = pbr.split_sum_table()[..., :2].astype(np.float64)
    for m in np.linspace(0, 1, 11):
        out = pbr.shade(np.ones(3), m, ab, np.ones(3), np.ones(3))
        np.testing.assert_allclose(out, 1.0, atol=1e-12)


def test_the_irradiance_cube_is_the_exact_sum(tmp_path):
    """The irradiance cube read bilinearly against the sum over every texel, on the
    studio (three softboxes and a small bright source) at random normals: median within
    0.1%, 95th percentile within 1% (spherical harmonics of order 2 were 5% and 55%)."""
    from vkenv.cubemap import sample_cube_bilinear
    from vkenv.environment import generate_faces

    faces = generate_faces("studio", 64).faces[..., :3].astype(np.float64)
    rng = np.random.default_rng(3)
    n = rng.normal(size=(2000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    exact = pbr.irradiance_at(faces, n, bins=64)
    got = sample_cube_bilinear(pbr.irradiance_cube(faces)[..., :3].astype(np.float64), n)
    lum = np.array([0.2126, 0.7152, 0.0722])
    err = np.abs(got @ lum - exact @ lum) / (exact @ lum)
    assert np.median(err) < 1e-3 and np.percentile(err, 95) < 0.01
    # energy: a constant sky's irradiance over pi is that constant (within 0.2%: a bin
    # that straddles the horizon counts wholly on the side of its mean direction)
    np.testing.assert_allclose(pbr.irradiance_at(constant_faces(8, 2.5), n[:10]), 2.5, rtol=2e-3)


# --- on the GPU ---------------------------------------------------------------------
def _env(tmp_path, value=1.0) -> str:
    from vkenv.images import write_float

    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        write_float(tmp_path / f"{name}.exr", np.full((16, 16, 3), value, np.float32))
    return str(tmp_path / "{face}.exr")


def _grid_scene(src, materials, spheres="analytic", size=(440, 120)):
    """One sphere a material, in rows of 11, seen from the front."""
    rows = math.ceil(len(materials) / 11)
    objs = [
        {"position": [2.2 * (k % 11) - 11.0, 2.2 * (rows / 2 - k // 11 - 0.5), 0.0],
         "material": m}
        for k, m in enumerate(materials)
    ]  # fmt: skip
    return scene_from_dict(
        {
            "camera": {"eye": [0, 0, 60], "target": [0, 0, 0], "fov_y": 2.6 * rows, "far": 200},
            "environment": {"source": src, "background": False},
            "render": {"width": size[0], "height": size[1], "samples": 1, "spheres": spheres},
            "objects": objs,
        }
    )


@pytest.mark.parametrize("spheres", ["analytic", "mesh"])
def test_the_white_furnace_holds_at_every_roughness_and_metalness(ctx, tmp_path, spheres):
    """White pbr spheres in a white sky reflect exactly the sky: roughness 0..1 by 0.1,
    metallic 0, 0.5, 1, every pixel of every sphere within 2e-3 of 1 (the half-float
    prefiltered map's rounding)."""
    from vkenv import Renderer

    mats = [
        {"model": "pbr", "base_colour": [1, 1, 1], "metallic": m, "roughness": float(r)}
        for m in METALLIC
        for r in ROUGHNESS
    ]
    scene = _grid_scene(_env(tmp_path), mats, spheres, size=(440, 130))
    with Renderer(scene, context=ctx, float_output=True) as r:
        img = r.render()[..., :3]
        ids = r.aovs(("object",))["object"]
    for k in range(len(mats)):
        px = img[ids == k]
        assert len(px) > 20, k
        assert np.abs(px - 1.0).max() < 2e-3, (mats[k], np.abs(px - 1.0).max())


def test_the_white_furnace_holds_with_dynamic_maps(ctx, tmp_path):
    """Three white pbr objects near each other (a sphere, an analytic sphere, a torus),
    each reading its dynamic cube map of the others (2 rounds) in a white sky: they see
    only white, so every pixel stays within 1.5e-3 of 1 (measured 4.9e-4: the maps' half
    floats)."""
    from vkenv import Renderer

    objs = [
        {"shape": "sphere", "position": [-1.6, 0, 0], "material": {"model": "pbr",
         "roughness": 0.0, "base_colour": [1, 1, 1]}},
        {"shape": "torus", "position": [1.6, 0, 0], "rotation": [70, 0, 0],
         "material": {"model": "pbr", "roughness": 0.5, "metallic": 0.0}},
        {"shape": "cube", "position": [0, 0, -1.2], "material": {"model": "pbr",
         "roughness": 0.3, "metallic": 0.5}},
    ]  # fmt: skip
    scene = scene_from_dict(
        {
            "camera": {"eye": [0, 1.0, 6.0], "target": [0, 0, 0]},
            "environment": {"source": _env(tmp_path), "background": False},
            "render": {"width": 96, "height": 64, "samples": 1, "bounces": 2, "probe_size": 32},
            "objects": objs,
        }
    )
    with Renderer(scene, context=ctx, float_output=True) as r:
        img = r.render()[..., :3]
        ids = r.aovs(("object",))["object"]
        assert r.plan.probes == (0, 1, 2)
    for k in range(3):
        px = img[ids == k]
        assert len(px) > 50 and np.abs(px - 1.0).max() < 1.5e-3, (k, np.abs(px - 1.0).max())


def _pixel_rays(scene) -> np.ndarray:
    """(H, W, 3) unit directions from the eye through each pixel's centre."""
    cam, r = scene.camera, scene.render
    f = np.subtract(cam.target, cam.eye)
    f /= np.linalg.norm(f)
    right = np.cross(f, cam.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    t = math.tan(math.radians(cam.fov_y) / 2)
    x = ((np.arange(r.width) + 0.5) / r.width * 2 - 1) * t * r.width / r.height
    y = (1 - (np.arange(r.height) + 0.5) / r.height * 2) * t
    d = f + x[None, :, None] * right + y[:, None, None] * up
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def test_the_shader_is_its_cpu_reference(ctx, tmp_path):
    """Grey spheres (base 0.5) of metallic 0, 0.5, 1 and roughness 0..1, with and without
    multiple scattering, in a sky of 0.7: every pixel within 0.2% of vkenv.pbr.shade at its
    own n.v (from the normal AOV), roughness and metalness (measured: 0.024%; the bound
    leaves 8x for float rounding and the sampler's 8-bit filtering weights): the table,
    the energy terms and the mix read as the CPU's."""
    from vkenv import Renderer

    mats = [
        {"model": "pbr", "base_colour": [0.5] * 3, "metallic": m, "roughness": float(r),
         "multiscatter": ms}
        for ms in (True, False)
        for m in METALLIC
        for r in ROUGHNESS
    ]  # fmt: skip
    scene = _grid_scene(_env(tmp_path, 0.7), mats, size=(440, 240))
    with Renderer(scene, context=ctx, float_output=True) as r:
        img = r.render()[..., :3]
        a = r.aovs(("object", "normal"))
    nv = np.clip(-np.sum(a["normal"] * _pixel_rays(scene), -1), 1e-4, 1)
    table = pbr.split_sum_table()
    for k, m in enumerate(mats):
        sel = (a["object"] == k) & (nv > 0.05)  # a silhouette pixel's normal is its centre's
        ab = pbr.table_lookup(table, nv[sel], np.full(sel.sum(), m["roughness"]))
        light = np.full(3, 0.7)
        want = pbr.shade(np.full(3, 0.5), m["metallic"], ab, light, light, m["multiscatter"])
        err = np.abs(img[sel] - want).max() / 0.7
        assert err < 2e-3, (m, err)


def test_fresnel_rises_to_one_at_grazing_angles(ctx, tmp_path):
    """A black dielectric mirror in a white sky reflects Schlick's Fresnel of ior 1.5: 0.04
    head-on, rising to 1 at the silhouette; every pixel within 3e-3 of Schlick at its n.v
    (measured 1e-3: the table's bilinear read) and within 0.05 of the exact unpolarised
    Fresnel of a dielectric of ior 1.5 (measured 0.036: Schlick's own departure from it,
    largest near n.v 0.15)."""
    from vkenv import Renderer

    mat = {"model": "pbr", "base_colour": [0, 0, 0], "metallic": 0.0, "roughness": 0.0}
    scene = scene_from_dict(
        {
            "camera": {"eye": [0, 0, 40], "target": [0, 0, 0], "fov_y": 3.0},
            "environment": {"source": _env(tmp_path), "background": False},
            "render": {"width": 200, "height": 200, "samples": 1, "spheres": "analytic"},
            "objects": [{"material": mat}],
        }
    )
    with Renderer(scene, context=ctx, float_output=True) as r:
        img = r.render()[..., 1]
        a = r.aovs(("object", "normal"))
    nv = -np.sum(a["normal"] * _pixel_rays(scene), -1)
    sel = (a["object"] == 0) & (nv > 0.02)
    c = nv[sel]
    schlick = 0.04 + 0.96 * (1 - c) ** 5
    assert np.abs(img[sel] - schlick).max() < 3e-3
    sin_t = np.sqrt(1 - c**2) / 1.5
    cos_t = np.sqrt(1 - sin_t**2)
    rs = ((c - 1.5 * cos_t) / (c + 1.5 * cos_t)) ** 2
    rp = ((cos_t - 1.5 * c) / (cos_t + 1.5 * c)) ** 2
    assert np.abs(img[sel] - (rs + rp) / 2).max() < 0.05
    assert img[sel][c > 0.99].mean() == pytest.approx(0.04, abs=2e-3)
    assert img[sel][c < 0.05].min() > 0.6


def test_textures_are_read_at_their_uv_with_srgb_base_colour(ctx, tmp_path):
    """A mirror metal (roughness 0) in a white sky shows its base colour head-on: a glTF
    plane whose base colour texture is two halves, sRGB 128 red | sRGB 128 green, shows
    linear 0.216 red on the left and 0.216 green on the right (decoded as sRGB, not read
    as 0.502)."""
    from helpers import halves_plane_glb

    from vkenv import Renderer

    halves_plane_glb(tmp_path / "plane.glb")
    scene = scene_from_dict(
        {
            "camera": {"eye": [0, 0, 40], "target": [0, 0, 0], "fov_y": 2.0},
            "environment": {"source": _env(tmp_path), "background": False},
            "render": {"width": 64, "height": 64, "samples": 1},
            "objects": [{"mesh": "plane.glb"}],
        },
        base_dir=tmp_path,
    )
    with Renderer(scene, context=ctx, float_output=True) as r:
        img = r.render()[..., :3]
    want = ((128 / 255 + 0.055) / 1.055) ** 2.4
    left, right = img[20:44, 6:18], img[20:44, 46:58]  # away from the texels' blend
    np.testing.assert_allclose(left.mean((0, 1)), [want, 0, 0], atol=3e-3)
    np.testing.assert_allclose(right.mean((0, 1)), [0, want, 0], atol=3e-3)


def test_pbr_family_is_refused_where_it_is_not_drawn_yet(tmp_path, monkeypatch):
    """The lecture's undecoded colour refuses the pbr model; traced reflections refuse a
    model that says it cannot be traced (the clearcoat made so here: it traces, as the pbr
    model does, tests/test_traced_pbr.py)."""
    from dataclasses import replace

    from vkenv import materials
    from vkenv.errors import SceneError
    from vkenv.prepare import prepare

    traced = {"reflections": "traced", "bounces": 1}
    two = [{"material": {"model": "clearcoat"}}, {"position": [3, 0, 0]}]
    assert 0 in prepare(scene_from_dict({"render": traced, "objects": two})).traced.traced
    untraced = replace(materials.MATERIAL_MODELS["clearcoat"], traceable=False)
    monkeypatch.setitem(materials.MATERIAL_MODELS, "clearcoat", untraced)
    for model, render, why in (
        ("clearcoat", traced, "not traced yet"),
        ("pbr", {"color": "lecture"}, "needs linear light"),
    ):
        obj = {"material": {"model": model}}
        scene = scene_from_dict({"render": render, "objects": [obj, {"position": [3, 0, 0]}]})
        with pytest.raises(SceneError, match=why):
            prepare(scene)


@pytest.mark.slow
def test_a_gltf_file_renders_from_the_command_line(tmp_path):
    """`vkenv render model.glb` (its first camera), `--camera NAME`, `--mesh FILE` into
    the default scene: each a picture under the validation layer; a camera the file lacks
    and a pbr scene for the OpenGL comparison are one line and exit 1."""
    from PIL import Image

    from tests.helpers import run_vkenv
    from vkenv.environment import assets_dir

    asset = assets_dir() / "models" / "showcase.glb"
    for extra in ((), ("--camera", "above"), ("--mesh", asset)):
        out = tmp_path / f"out{len(extra)}.png"
        args = ("render", *(() if extra and extra[0] == "--mesh" else (asset,)), *extra)
        res = run_vkenv(*args, "--size", "96x72", "-o", out)
        assert res.returncode == 0, res.stderr
        img = np.asarray(Image.open(out))
        assert img.shape[:2] == (72, 96) and img[..., :3].std() > 5
    for args in (
        ("render", asset, "--camera", "top", "-o", tmp_path / "x.png"),
        ("compare-gl", asset, "-o", tmp_path / "cmp"),
    ):
        res = run_vkenv(*args)
        assert res.returncode == 1 and res.stderr.count("\n") == 1, res.stderr
        assert not (tmp_path / "x.png").exists()


@pytest.mark.slow
def test_materials_turn_pbr_and_back_on_a_built_renderer(ctx):
    """Renderer.set_materials from mirrors to pbr and back on a renderer built with
    everything (the textures' pass among them): each frame as a fresh renderer draws it,
    byte for byte; on one built for mirrors alone, a one-line refusal to make a new one."""
    from vkenv import Renderer
    from vkenv.errors import GpuError
    from vkenv.materials import Material

    scene = scene_from_dict(
        {
            "render": {"width": 64, "height": 48, "samples": 1},
            "objects": [{}, {"shape": "torus", "position": [2.5, 0, 0]}],
        }
    )
    pbr_mat = Material(model="pbr", base_colour=(1.0, 0.78, 0.34), roughness=0.3)
    with Renderer(scene, context=ctx, everything=True) as r:
        first = r.render()
        r.set_materials(pbr_mat)
        turned = r.render()
        r.set_materials(Material())
        back = r.render()
    objs = tuple(replace(o, material=pbr_mat) for o in scene.objects)
    with Renderer(replace(scene, objects=objs), context=ctx, everything=True) as r:
        fresh = r.render()
    np.testing.assert_array_equal(turned, fresh)
    np.testing.assert_array_equal(back, first)
    with Renderer(scene, context=ctx) as r, pytest.raises(GpuError, match="make a new renderer"):
        r.set_materials(pbr_mat)


@pytest.mark.slow
def test_a_turned_dimmed_environment_turns_the_diffuse_too(ctx):
    """The studio turned 90° about +Y and dimmed to a quarter, seen from a camera turned
    with it about a centred sphere, is the unturned studio's picture times 0.25: the
    irradiance is read through the environment's turn as the reflections are (the turn's
    sign found from a mirror), within 1e-3 of the picture's mean."""
    from vkenv import Renderer

    def picture(material, yaw, intensity, eye):
        scene = scene_from_dict(
            {
                "camera": {"eye": eye, "target": [0, 0, 0], "fov_y": 30},
                "environment": {"source": "studio", "rotation": [yaw, 0, 0],
                                "intensity": intensity, "background": False},
                "render": {"width": 64, "height": 64, "samples": 1, "spheres": "analytic"},
                "objects": [{"material": material}],
            }
        )  # fmt: skip
        with Renderer(scene, context=ctx, float_output=True) as r:
            return r.render()[..., :3]

    mirror = {"model": "mirror"}
    rough = {"model": "pbr", "base_colour": [0.6, 0.5, 0.4], "metallic": 0.0, "roughness": 0.7}
    plain = {k: picture(m, 0.0, 1.0, [0, 0, 5]) for k, m in (("m", mirror), ("p", rough))}

    def turned(material, sign):
        return picture(material, 90.0, 0.25, [sign * 5.0, 0, 0]) / 0.25

    sign = min((1, -1), key=lambda s: np.abs(turned(mirror, s) - plain["m"]).mean())
    assert np.abs(turned(mirror, sign) - plain["m"]).mean() < 1e-3 * plain["m"].mean()
    diff = np.abs(turned(rough, sign) - plain["p"]).mean()
    assert diff < 1e-3 * plain["p"].mean(), diff
