"""Rendering on the GPU (lavapipe in CI) under the validation layer."""

from dataclasses import replace

import numpy as np
import pytest
from helpers import fail_with_difference
from reference import mirror_sphere, trace_sphere

from vkenv import Renderer, default_scene, scene_from_dict
from vkenv.colour import linear_to_srgb, srgb_to_linear
from vkenv.cubemap import select_face
from vkenv.environment import AXES_COLOURS
from vkenv.images import write_png
from vkenv.transforms import look_at, perspective

pytestmark = pytest.mark.vulkan


def sphere_scene(source, size=128, material=None, env=None, render=None, camera=None):
    return scene_from_dict(
        {
            "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 30, **(camera or {})},
            "environment": {"source": source, **(env or {})},
            "render": {"width": size, "height": size, "samples": 1, **(render or {})},
            "objects": [
                {"shape": "sphere", "segments": 256, "material": material or {"model": "mirror"}}
            ],
        }
    )


def random_faces(folder, n, seed=0):
    """Six faces of smooth random colour (bilinear-upsampled noise) saved as PNGs."""
    rng = np.random.default_rng(seed)
    coarse = rng.integers(0, 256, (6, n // 4 + 1, n // 4 + 1, 3)).astype(np.float64)
    x = np.linspace(0, n // 4, n)
    i0 = np.minimum(np.floor(x).astype(int), n // 4 - 1)
    f = x - i0
    fr, fc = f[None, :, None, None], f[None, None, :, None]
    rows = coarse[:, i0] * (1 - fr) + coarse[:, i0 + 1] * fr
    faces = rows[:, :, i0] * (1 - fc) + rows[:, :, i0 + 1] * fc
    faces = np.round(faces).astype(np.uint8)
    for name, face in zip(["px", "nx", "py", "ny", "pz", "nz"], faces, strict=True):
        write_png(folder / f"{name}.png", face)
    return str(folder / "{face}.png"), faces


def near_corner(dirs, n):
    """Directions within 1.5 texels (of a face of n) of a cube corner: there the
    specification leaves the filter's corner texel to the implementation."""
    a = np.sort(np.abs(dirs), axis=-1)
    return (a[..., 0] > (1 - 3 / n) * a[..., 2]) & (a[..., 1] > (1 - 3 / n) * a[..., 2])


def project(scene, point):
    cam, r = scene.camera, scene.render
    clip = (
        perspective(cam.fov_y, r.width / r.height, cam.near, cam.far)
        @ look_at(cam.eye, cam.target, cam.up)
        @ np.array([*point, 1.0])
    )
    ndc = clip[:2] / clip[3]
    return int((ndc[1] + 1) / 2 * r.height), int((ndc[0] + 1) / 2 * r.width)


def test_validation_layer_is_really_on(ctx):
    """A deliberate violation (a buffer with no usage) must be reported, or nothing is.
    Its message is taken back from the process's record too: a command run in this
    process later (`vkenv.cli.main` prints that record at exit under validation) failed
    with it."""
    from vkenv.gpu.instance import reported
    from vkenv.gpu.vk import vk

    start, count, kept = len(ctx.messages), reported.count, len(reported.messages)
    info = vk.VkBufferCreateInfo(size=16, usage=0, sharingMode=vk.VK_SHARING_MODE_EXCLUSIVE)
    buf = vk.vkCreateBuffer(ctx.device, info, None)
    vk.vkDestroyBuffer(ctx.device, buf, None)
    caught = ctx.messages[start:]
    del ctx.messages[start:]
    reported.count = count
    del reported.messages[kept:]
    assert any("usage" in m for m in caught), caught


def test_six_colour_cube_pins_the_face_convention(render):
    scene = sphere_scene("axes", size=192, env={"size": 16})
    img = render(scene)
    colour = {f: np.array(c, np.uint8) for f, c in enumerate(AXES_COLOURS)}
    # The sphere's centre faces the camera: it reflects straight back, towards +Z.
    assert np.array_equal(img[96, 96, :3], colour[4]), img[96, 96]
    # Points whose normals are 45 degrees off the view axis reflect along +-X and +-Y.
    s = np.sqrt(0.5)
    for point, face in (((s, 0, s), 0), ((-s, 0, s), 1), ((0, s, s), 2), ((0, -s, s), 3)):
        i, j = project(scene, point)
        assert np.array_equal(img[i, j, :3], colour[face]), (point, img[i, j])
    # The background straight ahead looks along -Z; its top edge still does (fov 30).
    assert np.array_equal(img[3, 96, :3], colour[5])
    # Every pixel whose reflected direction is well inside one face shows that face.
    hit, ndv, r, d = trace_sphere(scene.camera, 192, 192, (0, 0, 0), 1.0)
    dirs = np.where(hit[..., None], r, d)
    a = np.sort(np.abs(dirs), axis=-1)
    inside = a[..., 1] < 0.8 * a[..., 2]  # well away from any face edge
    # Silhouette pixels (n.v < 0.2) are where the tessellated sphere and the exact one
    # disagree about coverage; everywhere else the face must be exact.
    inside &= ~hit | (ndv > 0.2)
    expected = np.asarray(AXES_COLOURS, np.uint8)[select_face(dirs)]
    bad = inside & np.any(img[..., :3] != expected, axis=-1)
    assert bad.sum() == 0, f"{bad.sum()} pixels show the wrong face"


def test_mirror_sphere_matches_cpu_ray_traced_reference(render, tmp_path):
    n = 32  # texels 2.8 degrees wide: the mirror reads level 0 away from the rim (see below)
    pattern, faces = random_faces(tmp_path, n)
    scene = sphere_scene(pattern, size=256)
    img = render(scene)
    ref, hit, ndv = mirror_sphere(scene.camera, 256, 256, srgb_to_linear(faces / 255.0))
    ref8 = np.round(linear_to_srgb(ref) * 255).astype(np.int32)
    diff = np.abs(img[..., :3].astype(np.int32) - ref8).max(axis=-1)
    # Away from the silhouette (n.v > 0.5, 60 degrees) the reflected direction moves less
    # than a texel per pixel, so texture() picks level 0 as the reference does; nearer the
    # rim it minifies into blurred levels and the tessellated normals depart from exact ones.
    _, _, r, _ = trace_sphere(scene.camera, 256, 256, (0, 0, 0), 1.0)
    core = hit & (ndv > 0.5) & ~near_corner(r, n)
    background = ~hit
    # lavapipe filters sRGB texels with 8-bit bilinear weights and re-encodes to 8 bits:
    # one step of rounding on each side, so 2/255 bounds every pixel. Measured here: 79% of
    # channels exact, mean |diff| 0.21, 0.003% at 2; the bounds leave room for CPU features.
    chan = np.abs(img[..., :3].astype(np.int32) - ref8)
    ok = (
        diff[core].max() <= 2
        and diff[background].max() <= 2
        and chan[core].mean() < 0.3
        and (chan[core] == 0).mean() > 0.7
    )
    if not ok:
        fail_with_difference(
            "mirror_sphere",
            img,
            ref8,
            diff,
            f"max diff {diff[core].max()} (core), {diff[background].max()} "
            f"(background), mean {chan[core].mean():.3f}",
        )


def test_same_scene_renders_same_bytes(render):
    scene = replace(default_scene(), render=replace(default_scene().render, width=200, height=150))
    a, b = render(scene), render(scene)
    assert a.tobytes() == b.tobytes()


def test_blend_ends_equal_mirror_and_fixed_level(render):
    base = {"model": "blend", "lod": 4, "kr": "gold"}
    at0 = render(sphere_scene("sky", material={**base, "roughness": 0.0}))
    at1 = render(sphere_scene("sky", material={**base, "roughness": 1.0}))
    mirror = render(sphere_scene("sky", material={"model": "mirror", "kr": "gold"}))
    lod = render(sphere_scene("sky", material={"model": "lod", "lod": 4, "kr": "gold"}))
    assert np.array_equal(at0, mirror)
    assert np.array_equal(at1, lod)
    assert not np.array_equal(mirror, lod)


def test_kr_multiplies_linear_radiance(render):
    kr = (0.5, 0.25, 1.0)
    white = render(sphere_scene("sky-hdr", env={"background": False}), float_output=True)
    tinted = render(
        sphere_scene("sky-hdr", material={"kr": list(kr)}, env={"background": False}),
        float_output=True,
    )
    np.testing.assert_allclose(tinted[..., :3], white[..., :3] * kr, rtol=1e-6, atol=1e-7)


def test_float_output_is_linear_and_unclamped(render):
    img = render(sphere_scene("sky-hdr", size=256), float_output=True)
    assert img.dtype == np.float32
    assert img[..., :3].max() > 100  # the sun, reflected by the mirror sphere
    assert np.all(np.isfinite(img))


def test_lod_material_reads_the_gpu_mip_level(ctx, tmp_path):
    """textureLod(env, r, 3) equals a CPU bilinear lookup in level 3 of the GPU's chain."""
    pattern, _ = random_faces(tmp_path, 64, seed=7)
    scene = sphere_scene(
        pattern, size=128, material={"model": "lod", "lod": 3}, env={"background": False}
    )
    with Renderer(scene, context=ctx) as r:
        img = r.render()
        level = srgb_to_linear(r.cube.read_level(3) / 255.0)
    ref, hit, ndv = mirror_sphere(scene.camera, 128, 128, level)
    ref8 = np.round(linear_to_srgb(ref) * 255)
    _, _, r, _ = trace_sphere(scene.camera, 128, 128, (0, 0, 0), 1.0)
    core = hit & (ndv > 0.3) & ~near_corner(r, level.shape[1])
    diff = np.abs(img[..., :3] - ref8).max(axis=-1)[core]
    # Same rounding argument as the mirror test: 8-bit weights, 8-bit re-encode.
    assert diff.max() <= 2, diff.max()


def test_non_seamless_mode_shows_face_seams(render):
    mat = {"model": "lod", "lod": 3}
    seamless = render(sphere_scene("axes", material=mat, env={"size": 64}))
    seams = render(sphere_scene("axes", material=mat, env={"size": 64, "seamless": False}))
    pure = np.asarray(AXES_COLOURS, np.uint8)

    def mixed(img):
        px = img[..., :3].reshape(-1, 1, 3)
        return int((~np.any(np.all(px == pure[None], axis=-1), axis=-1)).sum())

    # Seamless filtering blends neighbouring faces across every edge the sphere shows;
    # without it each lookup stays on one face, so blended pixels nearly vanish.
    assert mixed(seamless) > 5 * max(mixed(seams), 1)


def test_multisampling_smooths_the_silhouette(render, tmp_path):
    for name in ["px", "nx", "py", "ny", "pz", "nz"]:
        write_png(tmp_path / f"{name}.png", np.full((4, 4, 3), 255, np.uint8))
    white = str(tmp_path / "{face}.png")

    def partial(samples):
        # A white sphere on black: without multisampling every pixel is one or the other.
        img = render(sphere_scene(white, env={"background": False}, render={"samples": samples}))
        m = img[..., :3].max(axis=-1)
        return int(((m > 0) & (m < 250)).sum())

    assert partial(1) == 0 and partial(4) > 100


def test_lecture_mode_filters_encoded_values(render, tmp_path):
    checker = (np.indices((32, 32)).sum(axis=0) % 2 * 255).astype(np.uint8)
    for name in ["px", "nx", "py", "ny", "pz", "nz"]:
        write_png(tmp_path / f"{name}.png", np.repeat(checker[..., None], 3, -1))
    mat = {"model": "lod", "lod": 4}
    srgb = render(sphere_scene(str(tmp_path / "{face}.png"), material=mat))
    lecture = render(
        sphere_scene(str(tmp_path / "{face}.png"), material=mat, render={"color": "lecture"})
    )
    # Level 4 averages the black/white checker: 0.5 in linear light is 188 in sRGB; the
    # lecture's UNORM path averages the encoded bytes instead and gets 128.
    assert abs(int(srgb[64, 64, 0]) - 188) <= 2
    assert abs(int(lecture[64, 64, 0]) - 128) <= 2


def test_turntable_reuses_pipelines_and_textures(ctx):
    scene = replace(
        default_scene(), render=replace(default_scene().render, width=96, height=72, samples=1)
    )
    with Renderer(scene, context=ctx) as r:
        first = r.render()
        objects = len(ctx.live_objects())
        frames = list(r.turntable(4))
        assert len(ctx.live_objects()) == objects
    assert np.array_equal(frames[0], first)
    assert not np.array_equal(frames[1], first)


def test_aovs_give_coverage_depth_normals_objects_and_directions(ctx):
    """The default scene's per-pixel data, single-sampled: coverage is 0 or 1; the two
    objects' masks split it; depth is finite exactly where covered and lies between the
    camera distance minus and plus the objects' extent; normals are unit and face the eye;
    the reflected direction is the mirror of the view ray about the normal."""
    from vkenv import AOVS, default_scene
    from vkenv.accuracy.measure import view_rays

    sc = default_scene().with_overrides(render={"width": 80, "height": 60, "samples": 1})
    with Renderer(sc, context=ctx, float_output=True) as r:
        before = r.render()
        a = r.aovs()
        assert np.array_equal(r.render(), before)  # the materials came back
    assert set(a) == set(AOVS)
    alpha, obj = a["alpha"], a["object"]
    assert set(np.unique(alpha)) == {0.0, 1.0}
    assert set(np.unique(obj)) == {-1.0, 0.0, 1.0}
    assert np.array_equal(obj >= 0, alpha == 1)
    assert np.isfinite(a["depth"]).sum() == (alpha == 1).sum()
    d = a["depth"][alpha == 1]
    assert d.min() > 2.5 and d.max() < 6
    n = a["normal"][alpha == 1]
    assert np.allclose(np.linalg.norm(n, axis=-1), 1, atol=1e-4)
    v = view_rays(sc)[alpha == 1]
    assert (np.einsum("ij,ij->i", n, v) < 1e-3).mean() > 0.99  # facing the eye
    mirror = v - 2 * np.einsum("ij,ij->i", v, n)[:, None] * n
    got = a["direction"][alpha == 1]
    assert np.median(np.einsum("ij,ij->i", mirror, got)) > 0.999


def test_no_background_is_transparent(ctx):
    from vkenv import default_scene

    sc = default_scene().with_overrides(
        render={"width": 80, "height": 60, "samples": 1}, environment={"background": False}
    )
    with Renderer(sc, context=ctx) as r:
        png = r.render()
    with Renderer(sc, context=ctx, float_output=True) as r:
        cover = r.aovs(("alpha",))["alpha"]
    assert np.array_equal(png[..., 3] == 255, cover == 1)
    assert np.array_equal(png[..., 3] == 0, cover == 0)


def test_a_rendered_frame_shows_itself_in_jupyter(ctx):
    from vkenv import Picture, default_scene

    sc = default_scene().with_overrides(render={"width": 40, "height": 30})
    with Renderer(sc, context=ctx) as r:
        pic = r.render()
    assert isinstance(pic, Picture) and isinstance(pic, np.ndarray)
    assert pic._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_float_frame_shows_itself_as_its_png_would(ctx):
    """An HDR scene's float frame, shown in Jupyter, goes through the tone map its 8-bit
    PNG gets (ACES for HDR), not a clip: its picture is the PNG's within 2/255 on 99.9% of
    the pixels (8 bits and MSAA resolved before the tone map in the shader, after it on
    the host); the Scene and the Renderer say what they are in a line."""
    import io

    from PIL import Image

    from vkenv import default_scene

    sc = default_scene().with_overrides(
        environment={"source": "sky-hdr"}, render={"width": 64, "height": 48, "samples": 1}
    )
    with Renderer(sc, context=ctx) as r:
        png = r.render()[..., :3].astype(int)
    with Renderer(sc, context=ctx, float_output=True) as r:
        pic = r.render()
        assert pic.tonemap == "aces" and repr(r).startswith("<Renderer 'default'")
    shown = np.asarray(Image.open(io.BytesIO(pic._repr_png_())))[..., :3].astype(int)
    assert np.percentile(np.abs(shown - png), 99.9) <= 2
    assert repr(sc) == (
        "<Scene 'default': 2 object(s) (mirror, blend), environment 'sky-hdr', 64x48, "
        "reflections maps>"
    )
