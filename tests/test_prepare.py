"""The host stage without a GPU: the decisions `prepare` makes, each from one place."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from vkenv import scene_from_dict
from vkenv.envdata import CubeFaces, Equirect, host_environment
from vkenv.formats import HALF_MAX, cube_bytes, cube_format, image_bytes
from vkenv.materials import MATERIAL_MODELS
from vkenv.prepare import prepare
from vkenv.scene import Scene
from vkenv.uniforms import TONEMAP_CODES


def scene(objects, env=None, render=None) -> Scene:
    return scene_from_dict(
        {
            "camera": {"eye": [0, 0.3, 3.2]},
            "environment": {"source": "sky", **(env or {})},
            "render": {"width": 96, "height": 96, "samples": 1, **(render or {})},
            "objects": objects,
        }
    )


def test_pure_plan_without_gpu():
    sc = scene([{"material": {"model": "lod", "lod": 5.5}}], {"background": False})
    p = prepare(sc).plan
    assert p.cube_levels == 7 and not p.depth and not p.prefiltered
    e = prepare(sc, everything=True).plan
    assert e.cube_levels == 9 and e.depth and e.prefiltered and e.memory > p.memory


@pytest.mark.parametrize(
    ("env", "render", "float_output", "tonemap"),
    [
        ({}, {}, False, "none"),  # LDR sky, auto: no tone map
        ({"source": "sky-hdr"}, {}, False, "aces"),  # HDR sky, auto: ACES
        ({"source": "sky-hdr"}, {}, True, "linear"),  # float output: linear, unclamped
        ({}, {}, True, "linear"),
        ({"source": "sky-hdr"}, {"tonemap": "reinhard"}, False, "reinhard"),
        ({}, {"tonemap": "aces"}, False, "aces"),
    ],
)
def test_tone_map_default_and_its_shader_code(env, render, float_output, tonemap):
    p = prepare(scene([{}], env, render), float_output=float_output)
    assert p.tonemap == tonemap
    # The TONEMAP specialisation constant (id 1) every object's pipeline gets.
    assert all(o.constants.tonemap == TONEMAP_CODES[tonemap] for o in p.objects)


def test_the_cube_format_decision():
    assert cube_format(hdr=False, lecture=False, peak=1, equirect=False) == "rgba8-srgb"
    assert cube_format(hdr=False, lecture=True, peak=1, equirect=False) == "rgba8"
    assert cube_format(hdr=False, lecture=False, peak=1, equirect=True) == "rgba16f"
    assert cube_format(hdr=True, lecture=False, peak=HALF_MAX, equirect=False) == "rgba16f"
    assert cube_format(hdr=True, lecture=True, peak=HALF_MAX * 1.01, equirect=True) == "rgba32f"


def test_host_environment_takes_the_format_from_the_sanitised_peak():
    faces = np.ones((6, 4, 4, 4), np.float32)
    faces[0, 0, 0, 0] = 1e6
    faces[1, 0, 0, 0] = np.nan
    env = host_environment(CubeFaces(faces, "sun"))
    assert env.format == "rgba32f" and env.sanitized.nonfinite == 1 and env.size == 4
    eq = host_environment(Equirect(np.zeros((8, 16, 4), np.uint8), "eq"), size=32)
    assert (eq.format, eq.input_format, eq.size) == ("rgba16f", "rgba8-srgb", 32)


def test_image_bytes_by_hand():
    # 256² cube, half float, 6 levels: 6 faces x 8 bytes x (256² + 128² + ... + 8²).
    assert cube_bytes(256, "rgba16f", 6) == 6 * 8 * (65536 + 16384 + 4096 + 1024 + 256 + 64)
    assert image_bytes(640, 480, "d32f", samples=4) == 640 * 480 * 4 * 4
    assert image_bytes(3, 5, "rgba8", levels=3) == 4 * (15 + 1 * 2 + 1)


def test_prefiltered_map_is_planned_at_the_cube_actually_sampled():
    """The plan used to size the prefiltered map from the source (18.0 MiB for a 512² sky
    that the plan shrinks to 256²): it is sized from the shrunk cube."""
    sc = scene(
        [{"material": {"model": "prefiltered", "roughness": 0.5}}],
        {"source": "axes", "size": 512},
        {"width": 64, "height": 64},
    )
    plan = prepare(sc).plan
    assert plan.cube_size < 512
    pre = next(i for i in plan.items if i.name.startswith("GGX-prefiltered"))
    layout = plan.prefilter
    assert pre.bytes == cube_bytes(plan.cube_size >> layout.first, "rgba16f", layout.stored)


def test_every_registered_model_prepares():
    for name, model in MATERIAL_MODELS.items():
        p = prepare(scene([{"material": {"model": name}}]))
        assert p.objects[0].constants.material == model.shader_id
        assert p.plan.prefiltered == model.prefiltered


def test_nothing_links_outside_the_repository():
    """A clone has nothing beside the repository: no tracked file may point out of it."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    res = subprocess.run(["git", "ls-files"], capture_output=True, text=True, cwd=root)
    if res.returncode != 0:
        pytest.skip("not a git checkout")
    needles = ("../" + "shared", "CONVENTIONS" + ".md")  # spelled apart: this file is tracked
    offenders = []
    for name in res.stdout.split():
        try:
            body = (root / name).read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        if any(n in body for n in needles):
            offenders.append(name)
    assert not offenders


@pytest.mark.parametrize(("source", "want"), [(256, 256), (512, 256), (1024, 256), (2048, 256)])
def test_the_cube_is_shrunk_to_the_smallest_size_the_screen_cannot_tell_apart(source, want):
    """96 px over 40 degrees: pixels as wide as the texels of a 216² face. A face is halved
    while it is more than twice that, so every source ends at 256² (never at 128², whose
    texels the pixels would show)."""
    env = host_environment(CubeFaces(np.zeros((6, source, source, 4), np.uint8), "black"))
    sc = scene([{}])
    plan = prepare(sc, environment=env).plan
    assert plan.cube_size == want and plan.base_level == (source // want).bit_length() - 1
    assert prepare(sc, environment=env, everything=True).plan.cube_size == source


def test_every_negative_and_non_finite_texel_is_zeroed_however_small():
    faces = np.ones((6, 4, 4, 4), np.float32)
    faces[0, 0, 0, 0] = -1e-6
    faces[1, 1, 1, 1] = -0.5
    faces[2, 2, 2, 2] = np.inf
    env = host_environment(CubeFaces(faces, "bad"))
    assert (env.sanitized.negative, env.sanitized.nonfinite) == (2, 1)
    data = env.data.faces[..., :3]
    assert np.isfinite(data).all() and (data >= 0).all()
    assert data[0, 0, 0, 0] == 0 and data[1, 1, 1, 1] == 0 and data[2, 2, 2, 2] == 0


@pytest.mark.slow
def test_bright_texels_cluster_per_sun_and_pack_within_their_buffer():
    """The small sun's 130 texels at 256² form a few clusters (each a light once the lobe is
    four times wider than it); the suns sky's three discs a few dozen; the packed list fits
    the buffer the plan allocates for it."""
    from vkenv import lights
    from vkenv.environment import generate_faces
    from vkenv.ggx import split_sun

    for sky, most in (("sky-hdr", 8), ("suns", 40)):
        _, split = split_sun(generate_faces(sky, 256).faces.astype(np.float32))
        sun = split.rows
        groups = lights.clusters(sun)
        assert 1 <= len(groups) <= most, (sky, len(groups))
        assert sorted(np.concatenate(groups).tolist()) == list(range(len(sun)))
        packed = lights.pack(sun)
        assert len(packed) <= lights.buffer_bytes(len(sun))
        header = np.frombuffer(packed[:16], np.uint32)
        assert header[0] == len(sun) and header[1] == len(groups)
        # Every cluster carries its texels' whole energy.
        rows = np.frombuffer(packed[lights.HEADER_BYTES :], np.float32)
        texels = rows[: 8 * len(sun)].reshape(-1, 8)
        table = rows[8 * len(sun) :].reshape(-1, 12)
        total = (texels[:, 4:7] * texels[:, 7:8]).sum(axis=0)
        assert np.allclose(table[:, 4:7].sum(axis=0), total, rtol=1e-5)


@pytest.mark.parametrize("sky", ["sky-hdr", "suns", "studio"])
def test_split_sun_splits_only_compact_sources_and_loses_nothing(sky):
    """The smooth part plus the lights is the environment, texel for texel; only compact
    sources are lights (each within SOURCE_SR, at most SPLIT_SOURCES, SPLIT_TEXELS texels
    together). The studio's softboxes (thousands of texels each) stay in the smooth part:
    split texel by texel they were 28,000 lights summed by every pixel."""
    from vkenv.cubemap import face_texel_directions
    from vkenv.environment import generate_faces
    from vkenv.ggx import SOURCE_SR, SPLIT_SOURCES, SPLIT_TEXELS, split_sun, texel_solid_angles

    faces = generate_faces(sky, 128).faces.astype(np.float32)
    smooth, split = split_sun(faces)
    rows = split.rows
    assert len(rows) <= SPLIT_TEXELS and split.sources <= SPLIT_SOURCES
    # put each light's excess back on its texel: the environment again
    dirs = face_texel_directions(128).reshape(-1, 3)
    where = {tuple(np.round(d, 6)): i for i, d in enumerate(dirs.astype(np.float32))}
    back = smooth[..., :3].reshape(-1, 3).astype(np.float64)
    for r in rows:
        back[where[tuple(np.round(r[:3], 6))]] += r[4:7]
    assert np.allclose(back, faces[..., :3].reshape(-1, 3), rtol=1e-5, atol=1e-6)
    assert rows[:, 7].sum() <= split.sources * SOURCE_SR + 1e-9
    omega = texel_solid_angles(128)
    assert np.isclose(
        rows[:, 7].sum(), omega.reshape(-1)[[where[tuple(np.round(r[:3], 6))] for r in rows]].sum()
    )
    if sky == "studio":
        assert split.left > 5000 and split.areas >= 3, split  # the softboxes stay
        assert 1 <= split.sources <= 4  # the bulb (and softbox pieces a face edge cut off)
    else:
        assert split.left == 0  # every sun is compact: the same split as before
