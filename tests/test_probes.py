"""Dynamic cube maps (render.bounces): each object that can see another reads a cube map
of the scene rendered from its centre. Its faces against the environment they should
show, the plan leaving them out where no object can see another, bounces between facing
mirrors, determinism, and the path-traced truth: a dynamic map must beat the environment
alone where objects reflect each other."""

from __future__ import annotations

import importlib.util
from dataclasses import replace

import numpy as np
import pytest
from helpers import ROOT
from test_gpu_render import near_corner, random_faces

from vkenv import Renderer, SceneObject, default_scene, scene_from_dict
from vkenv.colour import srgb_to_linear
from vkenv.cubemap import face_texel_directions, sample_cube_bilinear

pytestmark = pytest.mark.vulkan


def _two(env, bounces=1, probe=32, **render):
    return scene_from_dict(
        {
            "camera": {"eye": [0, 0.4, 4], "target": [0, 0, 0], "fov_y": 40},
            "environment": env,
            "render": {"width": 96, "height": 72, "samples": 1, "bounces": bounces,
                       "probe_size": probe, **render},
            "objects": [
                {"shape": "sphere", "material": {"model": "mirror"}},
                # a speck far off: the probe of the sphere shows the environment elsewhere
                {"shape": "sphere", "position": [0, 0, -30], "scale": 0.05},
            ],
        }
    )  # fmt: skip


def test_a_probe_shows_the_environment_in_every_direction(ctx, tmp_path):
    """The sphere's dynamic map, face by face, against the environment cube read in each
    texel's direction: the faces' orientation (a face is a camera's picture mirrored)."""
    n = 32
    pattern, faces = random_faces(tmp_path, n)
    scene = _two({"source": pattern, "size": n})
    with Renderer(scene, context=ctx, float_output=True) as r:
        r.render()
        probe = r.probes[0][0].read_level(0)[..., :3].astype(np.float64)
    dirs = face_texel_directions(n)
    want = sample_cube_bilinear(srgb_to_linear(faces / 255.0), dirs)
    speck = np.arccos(np.clip(-dirs[..., 2] / np.linalg.norm(dirs, axis=-1), -1, 1)) < 0.02
    ok = ~speck & ~near_corner(dirs, n)
    err = np.abs(probe - want).max(axis=-1)[ok]
    # the skybox reads with texture(): at a probe as fine as the cube, level 0 but for the
    # rounding of a half-float target and 8-bit filtering
    assert err.max() < 0.02, err.max()
    mirrored = np.abs(probe[:, :, ::-1] - want).max(axis=-1)[ok]
    assert mirrored.mean() > 10 * err.mean()


def test_each_round_draws_a_map_in_one_pass_and_an_object_only_where_it_is_seen(ctx):
    """All six faces of a map in one render pass over a six-layer target; the speck far
    down -z is drawn only into the sphere's -z face, the sphere only into the speck's +z."""
    with Renderer(_two({"source": "sky", "size": 16}, bounces=2), context=ctx) as r:
        passes = r.info.passes
    layered = [p for p in passes if p.startswith("render pass") and "6 layers" in p]
    assert len(layered) == 2 * 2  # rounds x probes
    assert len([p for p in passes if p.startswith("copy 6 layers")]) == 4
    meshes = [p for p in passes if "reflect.layered" in p]
    assert [m.split("layers ")[1].split(":")[0] for m in meshes] == ["5", "4", "5", "4"]


def test_a_device_that_cannot_draw_six_faces_in_a_pass_refuses_bounces(ctx, monkeypatch):
    """Neither layered drawing (VK_EXT_shader_viewport_index_layer) nor a six-view
    multiview pass: bounces are refused in one line, before anything is left made."""
    from vkenv.errors import GpuError

    before = ctx.content_bytes()
    monkeypatch.setattr(ctx, "info", replace(ctx.info, layer_output=False, multiview=0))
    with pytest.raises(GpuError, match=r"render\.bounces: .*VK_EXT_shader_viewport_index_layer"):
        Renderer(_two({"source": "sky", "size": 16}), context=ctx)
    assert ctx.content_bytes() == before  # what it had made is destroyed


def _probe_faces(ctx, monkeypatch, way: str) -> tuple[np.ndarray, list[str]]:
    """The `axes` environment's six faces in a dynamic map drawn ``way`` (a far speck is
    the other object), and the frame's passes."""
    from vkenv.passes import probe_build

    monkeypatch.setattr(probe_build, "FACE_DRAWING", (way,))
    sc = scene_from_dict(
        {
            "render": {"width": 16, "height": 16, "bounces": 1, "probe_size": 16},
            "environment": {"source": "axes", "size": 16},
            "objects": [{}, {"shape": "cube", "position": [30, 0, 0], "scale": 0.01}],
        }
    )
    with Renderer(sc, context=ctx) as r:
        r.render()
        faces = r.probes[0][0].read_level(0)[..., :3].astype(np.float64)
        return faces, r.info.passes


def test_multiview_is_used_only_where_it_draws_every_face(ctx, monkeypatch):
    """A six-view multiview pass into the six-layer face target (render pass, depth,
    view mask 0x3f), against the layered pass that draws the maps: measured on this
    machine's lavapipe 22.3.6, it clears every view but draws only the lowest (face 0 is
    the environment's +X red, faces 1-5 stay the clear colour; with mask 0b110 face 1 is
    drawn, face 2 is not), so the layered pass comes first (`FACE_DRAWING`) and multiview
    is only the way for a device without VK_EXT_shader_viewport_index_layer. Where a
    driver draws every view (a newer Mesa, a GPU), this test says so: both ways then give
    the same faces and the preference can follow the cheaper."""
    from vkenv.environment import AXES_COLOURS

    layered, lines = _probe_faces(ctx, monkeypatch, "layered")
    want = srgb_to_linear(np.asarray(AXES_COLOURS, np.float64) / 255.0)
    assert np.abs(layered.mean(axis=(1, 2)) - want).max() < 0.02
    assert any(p.endswith("6 layers") for p in lines), lines
    multiview, lines = _probe_faces(ctx, monkeypatch, "multiview")
    assert any(p.endswith("6 layers multiview") for p in lines), lines
    means = multiview.mean(axis=(1, 2))
    if np.abs(means - want).max() < 0.02:  # every view drawn: the same faces
        np.testing.assert_allclose(multiview, layered, atol=2e-3)
    else:  # the lowest view alone drawn, the others cleared: what lavapipe 22.3 does
        assert "llvmpipe" in ctx.info.name, means
        assert np.abs(means[0] - want[0]).max() < 0.02 and np.abs(means[1:]).max() == 0.0


def test_faces_seen_holds_every_point_of_the_sphere():
    """Points on and in random spheres, each in the face of its major axis: that face is
    always among those the sphere is drawn into; a small far sphere gets one face."""
    from vkenv.cubemap import direction_to_face_st
    from vkenv.transforms import faces_seen

    rng = np.random.default_rng(7)
    for _ in range(300):
        centre = rng.normal(size=3) * rng.uniform(0.1, 5.0)
        radius = float(rng.uniform(0.01, 2.0))
        seen = set(faces_seen(centre, radius))
        u = rng.normal(size=(400, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        pts = centre + u * radius * rng.uniform(0, 1, size=(400, 1)) ** (1 / 3)
        pts = pts[np.linalg.norm(pts, axis=1) > 1e-9]
        faces, _, _ = direction_to_face_st(pts)
        assert set(np.unique(faces).tolist()) <= seen, (centre, radius)
    assert faces_seen(np.array([10.0, 0.3, -0.2]), 0.5) == (0,)
    assert faces_seen(np.array([0.0, 0.0, 0.1]), 0.5) == tuple(range(6))


def test_no_object_can_see_another_no_probes(ctx):
    one = scene_from_dict({"render": {"bounces": 2}, "objects": [{"shape": "knot"}]})
    with Renderer(one, context=ctx) as r:
        assert r.plan.probes == () and not r.probes
        assert not any("probe" in o for o in ctx.live_objects())
        item = next(i for i in r.plan.items if i.name == "dynamic cube maps")
        assert not item.present and "no object can see another" in item.why
    lecture = replace(one, render=replace(one.render, bounces=0))
    with Renderer(lecture, context=ctx) as r:
        assert r.plan.probes == ()


def test_facing_mirrors_show_one_more_reflection_a_bounce(ctx):
    """Two mirror spheres facing each other: each round adds a reflection within the
    reflection, so the change from round to round shrinks (some 20 times a round)."""
    scene = scene_from_dict(
        {
            "camera": {"eye": [0, 1.2, 3.2], "target": [0, 0, 0], "fov_y": 45},
            "environment": {"source": "sky", "size": 64},
            "render": {"width": 96, "height": 72, "samples": 1, "probe_size": 32},
            "objects": [
                {"shape": "sphere", "position": [-0.9, 0, 0], "scale": 0.7},
                {"shape": "sphere", "position": [0.9, 0, 0], "scale": 0.7,
                 "material": {"model": "mirror", "kr": "gold"}},
            ],
        }
    )  # fmt: skip
    pictures = []
    for b in range(4):
        s = replace(scene, render=replace(scene.render, bounces=b))
        with Renderer(s, context=ctx, float_output=True) as r:
            pictures.append(r.render()[..., :3])
    steps = [np.abs(pictures[b + 1] - pictures[b]).mean() for b in range(3)]
    # measured: 2.1e-3, 7.8e-5, 4.6e-6 (mean linear change a round)
    assert steps[0] > 1e-3  # the other sphere appears in each
    assert steps[1] < 0.2 * steps[0] and 0 < steps[2] < 0.2 * steps[1]


def test_frames_with_probes_are_the_same_bytes(ctx):
    scene = _two({"source": "sky", "size": 32}, bounces=2, samples=4)
    with Renderer(scene, context=ctx) as r:
        a, b = r.render(), r.render()
    assert np.array_equal(a, b)


@pytest.mark.slow
def test_a_dynamic_map_beats_the_environment_where_objects_reflect_each_other(ctx):
    """The default scene against the path tracer (tools/scene_truth.py's mask): on the
    pixels whose reflected ray meets the other object the error falls from 60.5% to
    49.3% with one round (measured, 160x120, 64 paths a pixel); it is the parallax of a
    map captured at the object's centre that keeps it from falling further."""
    pytest.importorskip("mitsuba")
    from vkenv.truth import path_trace

    spec = importlib.util.spec_from_file_location("st", ROOT / "tools" / "scene_truth.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    d = default_scene()
    d = replace(d, render=replace(d.render, width=160, height=120, samples=1))
    truth = path_trace(d, samples=64, max_depth=16)
    with Renderer(d, context=ctx, float_output=True) as r:
        shown, hit = tool.seen_objects(d, r)
    other = (shown >= 0) & (hit >= 0) & (hit != shown)
    assert other.sum() > 50
    errors = []
    for b in (0, 1):
        s = replace(d, render=replace(d.render, bounces=b))
        with Renderer(s, context=ctx, float_output=True) as r:
            img = r.render()[..., :3]
        errors.append(float(np.abs(img[other] - truth[other]).sum() / truth[other].sum()))
    assert errors[1] < 0.9 * errors[0], errors


def test_a_spinning_turntable_turns_the_maps_environment_too(ctx):
    """With --spin the world's lookup turns each frame; the dynamic maps turn with it: a
    spinning frame equals the same frame rendered from a fresh renderer."""
    from vkenv.transforms import rotation

    scene = _two({"source": "sky", "size": 32}, bounces=1)
    turn = rotation(scene.camera.up, -40.0)
    with Renderer(scene, context=ctx) as r:
        r.render()
        spun = r.render(turn=turn)
    with Renderer(scene, context=ctx) as fresh:
        want = fresh.render(turn=turn)
    assert np.array_equal(spun, want)


@pytest.mark.opengl
def test_the_opengl_comparison_refuses_bounces():
    from vkenv.compare import compare_gl
    from vkenv.errors import GpuError

    scene = _two({"source": "sky", "size": 32}, bounces=1)
    with pytest.raises(GpuError, match=r"render\.bounces must be 0"):
        compare_gl(scene, frames=1)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["default", "facing-mirrors", "room"])
def test_dynamic_maps_beat_the_environment_alone_in_every_scene(ctx, name):
    """Each committed scene report's claim at a smaller size: where a pixel's reflected
    ray meets another object, one round of dynamic maps is closer to the path tracer than
    the environment alone (read as distant in the room: the two are not combined yet).
    Measured at 320x240, 256 paths: 63.9 -> 52.8%, 70.2 -> 51.8%, 34.4 -> 30.9%."""
    pytest.importorskip("mitsuba")
    from vkenv import load_scene
    from vkenv.accuracy.scene import scene_accuracy
    from vkenv.environment import assets_dir

    path = assets_dir() / "scenes" / f"{name}.toml"
    scene = default_scene() if name == "default" else load_scene(path)
    scene = replace(scene, render=replace(scene.render, width=160, height=120))
    rows, masks, _ = scene_accuracy(
        scene, paths=16, frames=1, context=ctx, rows="maps", truth_noise=False
    )
    assert masks["other"].sum() >= 20
    by = {r.bounces: r for r in rows if r.rough == "lecture" and r.bounces in (0, 1)}
    plain = next(r for r in rows if r.bounces == 0 and r.rough == "lecture" and "box" not in r.name)
    assert by[1].errors["other"] < 0.95 * plain.errors["other"], (by[1].errors, plain.errors)


def _room_pair(**render):
    """A mirror sphere off the room's capture point and a speck it cannot see much of."""
    return scene_from_dict(
        {
            "camera": {"eye": [1.2, 1.0, 3.4], "target": [1.4, 0.4, 0.8], "fov_y": 45},
            "environment": {"source": "room", "size": 64, "box_min": [-4, -1, -4],
                            "box_max": [4, 3, 4], "capture": [0, 1, 0]},
            "render": {"width": 96, "height": 72, "samples": 1, "probe_size": 64, **render},
            "objects": [
                {"shape": "sphere", "position": [1.5, 0.3, 1.0], "scale": 0.8,
                 "material": {"model": "mirror"}},
                {"shape": "sphere", "position": [-3.5, 2.5, -3.5], "scale": 0.02},
            ],
        }
    )  # fmt: skip


def test_a_dynamic_map_in_a_room_is_read_box_projected_from_its_objects_centre(ctx):
    """Inside a local environment a dynamic map (captured at the sphere's centre, off the
    room's capture point) read in the room's box gives the box-projected environment back:
    the probe sees the walls the room's cube shows, from where it is. Read as distant
    (probe_box = none) the same map puts the walls in the wrong place."""
    alone = _room_pair()  # bounces 0: the environment, box-projected
    pics = {}
    for name, scene in {
        "environment": alone,
        "auto": replace(alone, render=replace(alone.render, bounces=1)),
        "none": replace(alone, render=replace(alone.render, bounces=1, probe_box="none")),
    }.items():
        with Renderer(scene, context=ctx, float_output=True) as r:
            pics[name] = r.render()
            if name != "environment":
                assert r.plan.probes == (0, 1)
    sphere = pics["environment"][..., 3] > 0.999
    ref = pics["environment"][..., :3]
    err = {k: np.abs(pics[k][..., :3] - ref).max(axis=-1)[sphere] for k in ("auto", "none")}
    # the probe's 64² faces against the room's 64² cube: resolution at the grid lines
    # (measured: mean 0.0036, 1.0% of the pixels off by > 0.05; as distant 0.022, 14.4%)
    off = {k: float((v > 0.05).mean()) for k, v in err.items()}
    assert err["auto"].mean() < 0.006 and off["auto"] < 0.02, (err["auto"].mean(), off)
    assert off["auto"] * 5 < off["none"], off
    assert err["auto"].mean() * 4 < err["none"].mean()


def test_the_probe_box_is_the_environments_the_objects_bounds_or_a_given_one():
    from vkenv.prepare import prepare
    from vkenv.probing import probe_box

    scene = _room_pair(bounces=1)
    p = prepare(scene)
    assert probe_box(scene, p.objects, p.meshes) == ((-4.0, -1.0, -4.0), (4.0, 3.0, 4.0))
    bounds = replace(scene, render=replace(scene.render, probe_box="bounds"))
    lo, hi = probe_box(bounds, p.objects, p.meshes)
    assert np.allclose(lo, (-3.52, -0.5, -3.52), atol=1e-6)
    assert np.allclose(hi, (2.3, 2.52, 1.8), atol=1e-6)
    given = replace(scene, render=replace(scene.render, probe_box_min=(-1, -1, -1),
                                          probe_box_max=(5, 5, 5)))  # fmt: skip
    assert probe_box(given, p.objects, p.meshes) == ((-1, -1, -1), (5, 5, 5))
    assert probe_box(replace(scene, render=replace(scene.render, probe_box="none")),
                     p.objects, p.meshes) is None  # fmt: skip


@pytest.mark.parametrize(
    "render, field",
    [
        ({"probe_box_min": [0, 0, 0]}, "probe_box_max"),
        ({"probe_box_min": [0, 0, 0], "probe_box_max": [1, -1, 1]}, "probe_box_max"),
        ({"probe_box_min": [0, 0, 0], "probe_box_max": [1, 1, 1], "probe_box": "none"},
         "probe_box"),
    ],
)  # fmt: skip
def test_a_bad_probe_box_is_refused_naming_the_field(render, field):
    from vkenv import SceneError

    with pytest.raises(SceneError, match=f"render.{field}"):
        scene_from_dict({"render": render})


def test_a_prefiltered_material_reads_its_dynamic_maps_prefiltered_levels(ctx):
    """A rough prefiltered sphere beside a speck: its dynamic map, prefiltered every round
    (render.probe_samples 64 a texel, 64² faces), gives the environment's prefiltered picture back
    (512 samples, the 64² cube); the levels are remade in the dynamic maps' frame. With a
    second sphere close by instead of the speck, the blurred sphere shows it."""

    def pictures(second):
        pics = {}
        for bounces in (0, 1):
            scene = _two({"source": "sky", "size": 64}, bounces=bounces, probe=64)
            rough = replace(scene.objects[0].material, model="prefiltered", roughness=0.35)
            objs = (replace(scene.objects[0], material=rough), second or scene.objects[1])
            with Renderer(replace(scene, objects=objs), context=ctx, float_output=True) as r:
                pics[bounces] = r.render()
                first = r.aovs(("object",))["object"] == 0
                if bounces:
                    assert r.plan.probes == (0, 1)
                    assert any("prefilter_ggx" in p for p in r.info.passes)
                    names = [i.name for i in r.plan.items if i.present]
                    assert any("GGX-prefiltered levels" in n for n in names)
        sphere = first & (pics[0][..., 3] > 0.999)  # the first sphere's inner pixels
        return np.abs(pics[1][..., :3] - pics[0][..., :3]).max(axis=-1)[sphere]

    err = pictures(None)
    # measured (64 samples, 64² faces): mean 0.004 of a mean radiance 0.40, 99th pct 0.013;
    # 256 samples: 0.0006 (the prefilter's noise, not a misplaced level)
    p99 = np.percentile(err, 99)
    assert err.mean() < 0.01 and p99 < 0.04, (err.mean(), p99)
    near = SceneObject(shape="sphere", position=(2.0, 0.0, 0.4), scale=0.8)
    seen = pictures(near)
    assert np.percentile(seen, 99) > 5 * p99, (np.percentile(seen, 99), p99)


# What users bring: HDR skies with bright sources, dimmed, brightened, turned, mirrored,
# Z-up. The turns are the cube's own symmetries (quarter turns; Z-up is one), so a dynamic
# map's texels lie where the environment's do and the map adds no resampling: what is left
# is what the map got wrong. A general turn is the next test's.
HDR_VARIANTS = {
    "sky-hdr": {"source": "sky-hdr"},
    "suns dimmed": {"source": "suns", "intensity": 0.3},
    "sky-hdr quarter turns": {"source": "sky-hdr", "rotation": [90, 90, 0]},
    "suns turned mirrored z-up bright": {
        "source": "suns", "rotation": [-90, 0, 90], "mirror": True, "up": "+z", "intensity": 4,
    },
}  # fmt: skip


def _env_only_pictures(ctx, env, model, **render):
    """The first sphere's pixels of `_two` in ``env``, without and with dynamic maps."""
    pics = {}
    for bounces in (0, 1):
        scene = _two({"size": 64, **env}, bounces=bounces, probe=64, **render)
        mat = replace(scene.objects[0].material, model=model, roughness=0.3)
        objs = (replace(scene.objects[0], material=mat), scene.objects[1])
        with Renderer(replace(scene, objects=objs), context=ctx, float_output=True) as r:
            pics[bounces] = r.render()[..., :3].astype(np.float64)
            if bounces:
                assert 0 in r.plan.probes
            else:
                sphere = r.aovs(("object",))["object"] == 0
    return pics[0][sphere], pics[1][sphere]


def _robust_error(a, b):
    """The relative L1 difference of all but the 1% most different pixels."""
    diff = np.sort(np.abs(a - b).sum(axis=-1))[: int(0.99 * len(a))]
    return diff.sum() / a.sum()


@pytest.mark.parametrize("model", ["mirror", "prefiltered"])
@pytest.mark.parametrize("variant", list(HDR_VARIANTS))
def test_a_dynamic_map_carries_the_environments_light_unchanged(ctx, variant, model):
    """Where a sphere's dynamic map shows only the environment, the picture is the one
    without dynamic maps: the map holds linear, unclamped light (suns of 10^4), and the
    environment's intensity, rotation, up axis and mirror are applied once, not again
    when the map is read."""
    # the map's own prefiltered levels with as many samples as the environment's (fewer
    # leave noise that a sun of 10^4 makes large: 64 samples, 9% on sky-hdr)
    a, b = _env_only_pictures(ctx, HDR_VARIANTS[variant], model, probe_samples=512)
    # clipped to [0, 1], the suns' reflections lose everything above 1 (peak 1675 -> 0.94)
    assert b.max() > 0.8 * a.max(), (b.max(), a.max())
    # intensity applied twice scales every pixel by it once more
    energy = b.sum() / a.sum()
    assert 0.97 < energy < 1.03, energy
    # measured: mirror 1e-4 (the half-float faces' rounding), prefiltered 1.6% (the map's
    # prefilter and the environment's draw different samples); a turn applied twice, 20%+
    err = _robust_error(a, b)
    assert err < (0.002 if model == "mirror" else 0.03), err


def test_a_dynamic_map_in_a_turned_environment_is_read_turned_once(ctx):
    """A general turn (not a symmetry of the cube): the map resamples the
    environment once more, and nothing else changes."""
    a, b = _env_only_pictures(ctx, {"source": "sky", "rotation": [37, 23, -11]}, "mirror")
    err = _robust_error(a, b)
    # measured 3.6% (bilinear resampling of the 64² sky's checker edges and posts once
    # more); the turn applied twice, 31%
    assert err < 0.07, err


def test_dynamic_maps_reflect_the_environment_without_a_background(render):
    """environment.background = false leaves the picture's background out, not the
    reflections': the objects' pixels are the same bytes with and without it (the faces
    of a dynamic map left the sky out too, and every reflection of it came out black)."""
    from vkenv.scenefile import scene_from_dict

    pictures = []
    for background in (True, False):
        scene = scene_from_dict(
            {
                "environment": {"background": background},
                "render": {"width": 80, "height": 60, "samples": 1, "bounces": 1,
                           "probe_size": 16},
                "objects": [{"position": [-1.1, 0, 0]}, {"shape": "cube", "position": [1.2, 0, 0]}],
            }
        )  # fmt: skip
        pictures.append(render(scene))
    covered = pictures[1][..., 3] > 0
    assert covered.mean() > 0.2
    np.testing.assert_array_equal(pictures[0][covered][:, :3], pictures[1][covered][:, :3])
