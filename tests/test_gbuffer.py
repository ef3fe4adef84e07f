"""The surfaces (G-buffer) a later pass samples: written by their own pass, one sample a
pixel, sampled by a compute pass and read back (`Renderer.surfaces`). Held against the
AOVs, which draw the same quantities through the picture's own pipelines, and against
the projection for the depth buffer; culled where nothing reads them."""

from __future__ import annotations

import numpy as np
import pytest

from vkenv import Renderer
from vkenv.errors import GpuError
from vkenv.materials import MATERIAL_MODELS
from vkenv.scenefile import scene_from_dict
from vkenv.transforms import perspective


def scene(spheres="mesh", samples=1, width=48, height=36):
    return scene_from_dict(
        {
            "camera": {"eye": [0.4, 0.6, 3.4], "fov_y": 50},
            "environment": {"source": "sky", "prefilter_samples": 16},
            "render": {"width": width, "height": height, "samples": samples,
                       "spheres": spheres},
            "objects": [
                {"shape": "sphere", "position": [-0.7, 0, 0],
                 "material": {"model": "prefiltered", "roughness": 0.3}},
                {"shape": "torus", "position": [0.8, 0, 0], "rotation": [70, 0, 20],
                 "material": {"model": "blend", "roughness": 0.4}},
                {"shape": "cube", "position": [0, -1.3, -0.5], "scale": [3, 0.2, 2]},
            ],
        }
    )  # fmt: skip


@pytest.mark.parametrize("spheres", ["mesh", "analytic"])
@pytest.mark.parametrize("samples", [1, 4])
def test_the_surfaces_are_what_the_aovs_draw(ctx, spheres, samples):
    """Object numbers equal, normals within half-float rounding, view depths equal (at
    one sample a pixel; within a pixel's change where the picture is multisampled),
    wherever the pixel and its eight neighbours are one object (a multisampled picture's
    edges are means of several); the material models' ids; every surface seen from
    outside faces the eye."""
    sc = scene(spheres, samples)
    with Renderer(sc, context=ctx, float_output=True, surfaces=True) as r:
        s = r.surfaces()
        a = r.aovs(("alpha", "object", "normal", "depth"))
    obj = np.pad(s["object"], 1, constant_values=-2)
    h, w = s["object"].shape
    same = [obj[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] == s["object"]
            for dy in (-1, 0, 1) for dx in (-1, 0, 1)]  # fmt: skip
    whole = np.logical_and.reduce(same) & (a["alpha"] == 1.0)
    assert whole.sum() > 250 and set(np.unique(s["object"])) == {-1, 0, 1, 2}
    assert np.array_equal(s["object"][whole], a["object"][whole])
    assert np.array_equal(s["alpha"] == 1, s["object"] >= 0)
    if samples == 1:  # no means: every pixel the same
        assert np.array_equal(s["object"], a["object"])
    # one sample a pixel against a multisampled pixel's mean over the triangles covering
    # it: the normal and the depth change across a pixel by about this much
    near = (2e-3, 1e-6) if samples == 1 else (2e-2, 1e-2)
    assert np.abs(s["normal"][whole] - a["normal"][whole]).max() < near[0]
    assert np.allclose(s["depth"][whole], a["depth"][whole], rtol=near[1])
    ids = [MATERIAL_MODELS[o.material.model].shader_id for o in sc.objects]
    for i, model in enumerate(ids):
        assert np.all(s["model"][s["object"] == i] == model)
    assert np.all(s["model"][s["object"] < 0] == -1)
    covered = s["object"] >= 0
    assert np.all(s["front"][covered] == 1.0) and np.all(s["front"][~covered] == 0.0)


def test_the_depth_buffer_holds_the_projection_of_the_view_depth(ctx):
    sc = scene()
    with Renderer(sc, context=ctx, surfaces=True) as r:
        s = r.surfaces()
    cam = sc.camera
    proj = perspective(cam.fov_y, sc.render.width / sc.render.height, cam.near, cam.far)
    d = s["depth"][s["object"] >= 0].astype(np.float64)
    clip = proj @ np.stack([np.zeros_like(d), np.zeros_like(d), -d, np.ones_like(d)])
    assert np.allclose(s["z"][s["object"] >= 0], clip[2] / clip[3], atol=1e-6)
    assert np.all(s["z"][s["object"] < 0] == 0.0)  # cleared to the far plane (reversed)


def test_the_surfaces_pass_is_culled_where_nothing_reads_it(ctx):
    sc = scene()
    with Renderer(sc, context=ctx) as r:
        assert "g-buffer" not in [p.name for p in r.plan.passes]
        (item,) = [i for i in r.plan.items if i.name.startswith("surfaces (G-buffer)")]
        assert not item.present and item.why.startswith("culled")
        assert r._frame.res.peek("gbuffer") is None
        with pytest.raises(GpuError, match="surfaces=True"):
            r.surfaces()
    with Renderer(sc, context=ctx, surfaces=True) as r:
        names = [p.name for p in r.plan.passes]
        assert names.index("g-buffer") < names.index("g-buffer readback")
