"""The denoiser a user would pick (Intel Open Image Denoise, `vkenv.denoise`): its guides
are the raster's, it brings a noisy traced still nearer the converged one, it leaves the
environment's pixels alone, and `vkenv render --denoise` writes a picture or refuses."""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np
import pytest
from helpers import run_vkenv
from test_traced import small_default, traced

from vkenv import Renderer
from vkenv.accuracy.scene import relative_error
from vkenv.denoise import GUIDES, albedo_image, denoise
from vkenv.errors import VkenvError
from vkenv.scene import Material, Scene, SceneObject

pytest.importorskip("pyoidn")


def test_the_albedo_guide_is_each_objects_own_colour():
    objs = (
        SceneObject(material=Material(model="mirror", kr=(0.9, 0.5, 0.2))),
        SceneObject(material=Material(model="pbr", base_colour=(0.1, 0.2, 0.3))),
        SceneObject(material=Material(model="prefiltered", kr=(1.0, 0.0, 0.5))),
    )
    ids = np.array([[-1, 0, 1, 2, 7]], np.float32)
    got = albedo_image(Scene(objects=objs), ids)
    want = [[0, 0, 0], [0.9, 0.5, 0.2], [0.1, 0.2, 0.3], [1.0, 0.0, 0.5], [0, 0, 0]]
    np.testing.assert_allclose(got[0], want, atol=1e-6)


def test_without_pyoidn_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyoidn", None)
    pic = np.zeros((2, 2, 4), np.float32)
    guides = {"alpha": np.zeros((2, 2)), "normal": np.zeros((2, 2, 3)), "object": -np.ones((2, 2))}
    with pytest.raises(VkenvError, match=r"'denoise' extra"):
        denoise(pic, Scene(), guides)


def test_guides_of_another_size_are_refused():
    pic = np.zeros((4, 4, 4), np.float32)
    guides = {"alpha": np.zeros((2, 2)), "normal": np.zeros((2, 2, 3)), "object": -np.ones((2, 2))}
    with pytest.raises(VkenvError, match="2x2, the picture 4x4"):
        denoise(pic, Scene(), guides)


@pytest.mark.slow
def test_a_noisy_traced_still_comes_nearer_the_converged_one(ctx):
    """Two paths a pixel against 32 x 4 of the same renderer, on the rough knot (the
    mirror sphere has little noise): the denoised picture's error is well under the noisy
    one's (measured 0.27 -> 0.13 at 160x120; the rest is the denoiser's blur of the
    knot's fine reflections), and every pixel no object covers is the noisy picture's own
    value."""
    sc = traced(small_default(128, 96), bounces=2, samples=4)
    noisy_scene = replace(sc, render=replace(sc.render, trace_samples=2))
    ref_scene = replace(sc, render=replace(sc.render, trace_samples=32, accumulate=4))
    with Renderer(ref_scene, context=ctx, float_output=True) as r:
        ref = np.asarray(r.render())[..., :3]
    with Renderer(noisy_scene, context=ctx, float_output=True) as r:
        noisy = r.render()
        guides = r.aovs(GUIDES)
    out = denoise(noisy, noisy_scene, guides)
    assert out.tonemap == noisy.tonemap and out.shape == noisy.shape
    knot = (guides["alpha"] > 0) & (np.rint(guides["object"]) == 1)
    before = relative_error(np.asarray(noisy)[..., :3], ref, knot)
    after = relative_error(np.asarray(out)[..., :3], ref, knot)
    assert before > 0.15  # the noisy picture is noisy
    assert after < 0.7 * before, (before, after)
    shown = guides["alpha"] > 0
    np.testing.assert_array_equal(np.asarray(out)[~shown], np.asarray(noisy)[~shown])


@pytest.mark.slow
def test_render_denoise_writes_a_png_and_refuses_what_it_cannot_do(tmp_path):
    args = ("--reflections", "traced", "--bounces", "1", "--size", "48x36", "--samples", "1")
    out = tmp_path / "x.png"
    res = run_vkenv("render", *args, "--denoise", "-o", out)
    assert res.returncode == 0, res.stderr
    from PIL import Image

    with Image.open(out) as im:
        assert im.size == (48, 36) and im.mode in ("RGB", "RGBA")
    for extra in (("--turntable", "2"), ("--aov", "depth")):
        bad = tmp_path / "y.exr"
        res = run_vkenv("render", *args, "--denoise", *extra, "-o", bad)
        assert res.returncode == 1 and "--denoise" in res.stderr, res.stderr
        assert len(res.stderr.strip().splitlines()) == 1 and not bad.exists()


def test_the_hosts_8_bit_encoding_is_the_gpus(ctx):
    """--denoise tone-maps and encodes on the host: without denoising, that encoding of
    the float picture is the GPU's 8-bit picture within one step."""
    from vkenv.cli.render import host_encoded

    sc = small_default(48, 36)
    with Renderer(sc, context=ctx) as r:
        gpu = r.render()
    with Renderer(sc, context=ctx, float_output=True) as r:
        host = host_encoded(r.render(), 8)
    assert host.dtype == np.uint8
    diff = np.abs(host.astype(int) - gpu.astype(int))
    assert diff.max() <= 1, diff.max()
