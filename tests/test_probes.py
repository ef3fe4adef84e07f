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

from vkenv import Renderer, default_scene, scene_from_dict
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
        probe = r._probes[0][0].read_level(0)[..., :3].astype(np.float64)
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


def test_no_object_can_see_another_no_probes(ctx):
    one = scene_from_dict({"render": {"bounces": 2}, "objects": [{"shape": "knot"}]})
    with Renderer(one, context=ctx) as r:
        assert r.plan.probes == () and not r._probes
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
    rows, masks, _ = scene_accuracy(scene, paths=16, frames=1, context=ctx)
    assert masks["other"].sum() >= 20
    by = {r.bounces: r for r in rows if r.rough == "lecture" and r.bounces in (0, 1)}
    plain = next(r for r in rows if r.bounces == 0 and r.rough == "lecture" and "box" not in r.name)
    assert by[1].errors["other"] < 0.95 * plain.errors["other"], (by[1].errors, plain.errors)
