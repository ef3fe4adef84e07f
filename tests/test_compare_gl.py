"""Vulkan against OpenGL (the lecture's GLSL 400 shaders through moderngl on EGL, Mesa's
llvmpipe): the same scene must give the same picture and the same mip chain."""

import numpy as np
import pytest
from helpers import run_vkenv, save_failure

from vkenv import Renderer, geometry
from vkenv.compare import (
    chain_difference,
    compare_gl,
    comparison_matrix,
    difference,
    heatmap,
    msaa_case,
)
from vkenv.scenefile import scene_from_dict

pytestmark = pytest.mark.vulkan
opengl = pytest.mark.opengl


@pytest.fixture(scope="session")
def gl_context():
    from vkenv.gl import open_gl

    ctx = open_gl()
    yield ctx
    ctx.release()


@pytest.fixture(scope="session")
def knot_obj(tmp_path_factory):
    path = tmp_path_factory.mktemp("mesh") / "knot.obj"
    return str(geometry.write_obj(geometry.torus_knot(segments=128, sides=16), path))


@pytest.fixture(scope="session")
def equirects(tmp_path_factory):
    from vkenv.compare import write_equirects

    return write_equirects(tmp_path_factory.mktemp("equirect"))


def _cases():
    return [name for name, _ in comparison_matrix("knot.obj", {"ldr": "a", "hdr": "b"})]


@opengl
@pytest.mark.parametrize("name", _cases())
def test_vulkan_and_opengl_draw_the_same_picture(ctx, gl_context, knot_obj, equirects, name):
    scene = dict(comparison_matrix(knot_obj, equirects))[name]
    c = compare_gl(scene, frames=0, vk_context=ctx, gl_context=gl_context)
    d = c.difference
    # Both APIs run llvmpipe's own rasterizer and sampler, and the mip chains are equal
    # (test below), so nothing may differ by convention. What remains is floating-point
    # rounding between the two compiled shaders (the lecture transforms normals by V*M, the
    # Vulkan port by its inverse transpose; two GLSL front ends): a 1-ulp change in the
    # reflected vector can move one bilinear weight across an 8-bit step. Measured over
    # this matrix: at most 1/255, in at most 0.049% of pixels, isolated and inside the
    # objects. Bound: 1/255 in at most 0.1% of pixels.
    if not (d.max_abs <= 1 and d.share_differing <= 1e-3):
        folder = save_failure(
            f"compare_gl/{name}", vulkan=c.vulkan, opengl=c.opengl, difference=heatmap(d.diff)
        )
        pytest.fail(
            f"{name}: max {d.max_abs}/255, {100 * d.share_differing:.3f}% of "
            f"pixels differ; images in {folder}"
        )
    assert d.flip_mean < 1e-3


@opengl
def test_msaa_resolve_is_where_the_apis_differ(ctx, gl_context):
    """Measured apart: Mesa's GL sRGB resolve blit moves flat pixels by 1/255 (about 45%
    of them); Vulkan's render-pass resolve leaves a flat pixel exactly as at 1x."""
    from dataclasses import replace

    from vkenv.gl import GLRenderer

    _, scene4 = msaa_case()
    scene1 = replace(scene4, render=replace(scene4.render, samples=1))
    imgs = {}
    for samples, scene in ((1, scene1), (4, scene4)):
        with Renderer(scene, context=ctx) as r:
            imgs["vk", samples] = r.render()[..., :3].astype(int)
        with GLRenderer(scene, context=gl_context) as g:
            imgs["gl", samples] = g.render()[..., :3].astype(int)
    from numpy.lib.stride_tricks import sliding_window_view

    win = sliding_window_view(
        np.pad(imgs["vk", 1], ((1, 1), (1, 1), (0, 0)), mode="edge"), (3, 3), axis=(0, 1)
    )
    flat = (win.max(axis=(-1, -2)) == win.min(axis=(-1, -2))).all(-1)
    assert flat.sum() > 1000
    assert np.array_equal(imgs["vk", 4][flat], imgs["vk", 1][flat])
    gl_shift = np.abs(imgs["gl", 4] - imgs["gl", 1])[flat]
    assert gl_shift.max() <= 1
    both = difference(imgs["vk", 4].astype(np.uint8), imgs["gl", 4].astype(np.uint8), flip=False)
    # The whole picture: the resolve's 1/255 everywhere, up to 2/255 on edges.
    assert both.max_abs <= 2 and both.mean_abs < 0.5


@opengl
# The lecture's UNORM mode concerns 8-bit sources only: HDR is tried in sRGB mode alone.
@pytest.mark.parametrize(
    ("source", "color"),
    [
        ("sky", "srgb"),
        ("sky", "lecture"),
        ("axes", "srgb"),
        ("axes", "lecture"),
        ("sky-hdr", "srgb"),
    ],
)
def test_blit_and_glgeneratemipmap_make_the_same_chain(ctx, gl_context, source, color):
    from vkenv.gl import GLRenderer

    scene = scene_from_dict(
        {
            "environment": {"source": source, "size": 64},
            "render": {"width": 8, "height": 8, "color": color},
        }
    )
    with (
        Renderer(scene, context=ctx, everything=True) as r,
        GLRenderer(scene, context=gl_context) as g,
    ):
        vk_levels = [r.cube.read_level(i) for i in range(r.cube.levels)]
        gl_levels = [g.read_level(i) for i in range(g.levels)]
    report = chain_difference(vk_levels, gl_levels)
    assert [row["size"] for row in report] == [64, 32, 16, 8, 4, 2, 1]
    # Measured: bit-identical on every level, for sRGB, UNORM and half float.
    assert all(row["max_abs"] == 0 for row in report), report


def test_heatmap_has_a_colour_bar_and_title():
    diff = np.zeros((32, 48), np.int32)
    diff[10:20, 10:20] = 3
    img = heatmap(diff)
    assert img.shape[0] > 32 and img.shape[1] > 48 + 16  # room for the bar and labels
    assert img.dtype == np.uint8 and img.shape[2] == 3


@opengl
def test_compare_gl_command(tmp_path):
    res = run_vkenv(
        "compare-gl",
        "--size",
        "64x48",
        "--samples",
        "1",
        "--frames",
        "2",
        "-o",
        str(tmp_path / "c"),
    )
    assert res.returncode == 0, res.stderr
    for part in ("vulkan", "opengl", "diff"):
        assert (tmp_path / f"c-{part}.png").is_file()
    for figure in (
        "max |diff|",
        "mean |diff|",
        "pixels differing",
        "PSNR",
        "FLIP mean",
        "frame time",
    ):
        assert figure in res.stdout


def test_no_egl_gives_a_clear_message_and_vulkan_still_renders(tmp_path):
    # glvnd finds no EGL vendor library: what a machine without Mesa's EGL sees.
    env = {"__EGL_VENDOR_LIBRARY_FILENAMES": str(tmp_path / "none.json"), "PATH": "/usr/bin:/bin"}
    res = run_vkenv("compare-gl", "--size", "32x32", "-o", str(tmp_path / "c"), env=env)
    assert res.returncode == 1
    assert "libegl1" in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not list(tmp_path.glob("c-*.png"))
    res = run_vkenv("render", "--size", "32x32", "-o", str(tmp_path / "v.png"), env=env)
    assert res.returncode == 0, res.stderr


def test_missing_moderngl_is_named(monkeypatch):
    import sys

    from vkenv.errors import VkenvError
    from vkenv.gl import open_gl

    monkeypatch.setitem(sys.modules, "moderngl", None)  # import moderngl now fails
    with pytest.raises(VkenvError, match=r"pip install 'vkenv\[gl\]'"):
        open_gl()


@pytest.mark.slow
@opengl
def test_compare_gl_thresholds_set_the_exit_status_and_json_holds_the_figures(tmp_path):
    """For CI: --max-diff / --max-share fail with exit status 3 and say which was exceeded;
    --json writes every figure (with - the JSON alone on stdout, the summary on stderr)."""
    import json

    common = ["compare-gl", "--size", "48x36", "--frames", "1", "-o", tmp_path / "c"]
    ok = run_vkenv(*common, "--max-diff", "255", "--json", tmp_path / "c.json")
    assert ok.returncode == 0, ok.stderr
    figures = json.loads((tmp_path / "c.json").read_text())
    assert figures["passed"] is True and figures["width"] == 48
    assert {"max_abs", "share_differing", "psnr_db", "flip_mean", "vulkan_ms"} <= set(figures)
    bad = run_vkenv(*common, "--samples", "4", "--max-diff", "0", "--json", "-")
    assert bad.returncode == 3 and "--max-diff 0" in bad.stderr
    assert json.loads(bad.stdout)["passed"] is False
    assert run_vkenv(*common, "--max-share", "200").returncode == 1
