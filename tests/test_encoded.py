"""A multisampled sRGB picture keeps its samples encoded (vkenv/formats.py SHADER_ENCODED):
the shaders encode once a pixel, the resolve reads the samples through an sRGB view.

Held against the exact encode of the linear picture (the same scene into a float target,
tone-mapped on the host): where a pixel's samples agree, every channel within one level
and 99.5 % of them equal. Through the sRGB format itself (before, Mesa 25.0.7) the same
pixels were 96.5 % equal on the default scene (a level low on the whole: -0.03) and 72 %
under the bright sky (+0.24); encoded by the shaders, 99.9 % and 99.94 %.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vkenv import Renderer, default_scene
from vkenv.colour import linear_to_srgb, tonemap
from vkenv.formats import shader_encoded
from vkenv.scenefile import scene_from_dict


def _exact_encode(linear: np.ndarray) -> np.ndarray:
    return np.floor(linear_to_srgb(linear[..., :3]) * 255.0 + 0.5)


def _sized(scene, **render):
    return replace(scene, render=replace(scene.render, width=160, height=120, **render))


SCENES = {
    "default scene": _sized(default_scene(), samples=4),
    # a sun far above white, dimmed and tone-mapped, an environment turned
    "bright sky, dimmed": scene_from_dict(
        {
            "render": {
                "width": 160,
                "height": 120,
                "samples": 4,
                "exposure": 0.6,
                "tonemap": "aces",
            },
            "environment": {"source": "sky-hdr", "size": 64, "rotation": [0, 70, 0]},
            "objects": [
                {"shape": "sphere", "material": {"model": "mirror"}},
                {
                    "shape": "torus",
                    "position": [0.9, 0.3, 0.4],
                    "scale": 0.5,
                    "material": {"model": "blend", "roughness": 0.4, "lod": 3},
                },
            ],
        }
    ),
}


@pytest.mark.parametrize("name", SCENES)
def test_encoded_samples_give_the_exact_encode_of_the_linear_picture(ctx, name):
    """Where a pixel's samples agree (its one-sample float picture is its four-sample one:
    no silhouette), each channel is the exact encode of its tone-mapped light; edges are
    averages of encoded samples, within a level of it where the light is in range."""
    scene = SCENES[name]
    with Renderer(scene, context=ctx) as r:
        plan = r.prepared.plan
        assert shader_encoded(plan.target_format, plan.samples)
        pixels = r.render()[..., :3].astype(np.float64)
        method = r.prepared.display_tonemap
    with Renderer(scene, context=ctx, float_output=True) as r:
        four = r.render()[..., :3].astype(np.float64)  # exposed, not tone-mapped
    one_sample = replace(scene, render=replace(scene.render, samples=1))
    with Renderer(one_sample, context=ctx, float_output=True) as r:
        one = r.render()[..., :3].astype(np.float64)
    exact = np.floor(linear_to_srgb(tonemap(four, method, 1.0)) * 255.0 + 0.5)
    flat = (np.abs(four - one) <= 1e-4 * np.maximum(1.0, np.abs(one))).all(-1)
    assert flat.mean() > 0.7  # the test sees most of the picture
    off = (pixels - exact)[flat]
    assert np.abs(off).max() <= 1.0, f"{name}: {int(np.abs(off).max())} levels off"
    assert (off == 0).mean() >= 0.995, f"{name}: {(off == 0).mean():.4f} of channels equal"
    assert abs(off.mean()) < 0.01, f"{name}: {off.mean():+.3f} levels on the whole"
    if name == "default scene":  # no light out of range: the edges within a level too
        assert np.abs(pixels - exact).max() <= 1.0


def test_an_encoded_target_clears_to_the_encoded_colour(ctx):
    """Where no object and no skybox is, the background is the clear colour encoded: the
    same level as a one-sample picture's and the exact encode's."""
    clear = (0.2, 0.5, 0.8)
    scene = scene_from_dict(
        {
            "render": {"width": 64, "height": 48, "samples": 4, "clear": list(clear)},
            "environment": {"source": "sky", "size": 32, "background": False},
            "objects": [{"shape": "sphere", "scale": 0.3}],
        }
    )
    with Renderer(scene, context=ctx) as r:
        four = r.render()
    with Renderer(replace(scene, render=replace(scene.render, samples=1)), context=ctx) as r:
        one = r.render()
    corner = four[:4, :4, :3].reshape(-1, 3).astype(np.float64)
    expected = _exact_encode(np.array([[*clear, 1.0]]))[0]
    assert (corner == expected).all(), (corner[0], expected)
    assert np.abs(one[:4, :4, :3].astype(np.float64) - expected).max() <= 1.0
    assert (four[:4, :4, 3] == one[:4, :4, 3]).all()  # alpha linear, as the clear gave it
