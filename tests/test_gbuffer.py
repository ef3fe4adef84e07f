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


def _normal_mapped_file(path, texel, scale, turn):
    """Two flat quads facing +z (tangent +x), one node each turned by ``turn`` (a 3x3
    rotation): the left's material has a normal map of one texel value ``texel`` and
    normal scale ``scale``, the right's none."""
    import math as _math

    from vkenv.gltf.write import GlbWriter, Primitive

    pos = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]], np.float32)
    attrs = {
        "POSITION": pos,
        "NORMAL": np.tile([0, 0, 1.0], (4, 1)).astype(np.float32),
        "TEXCOORD_0": (pos[:, :2] + 0.5).astype(np.float32),
        "TANGENT": np.tile([1.0, 0, 0, 1], (4, 1)).astype(np.float32),
    }
    idx = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    w = GlbWriter()
    w.meshes += [[Primitive(attrs, idx, 0)], [Primitive(attrs, idx, 1)]]
    w.images.append(np.tile(np.array([*texel, 255], np.uint8), (4, 4, 1)))
    pbr = {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 1, "roughnessFactor": 0.3}
    w.materials += [
        {"pbrMetallicRoughness": pbr, "normalTexture": {"index": 0, "scale": scale}},
        {"pbrMetallicRoughness": pbr},
    ]
    # the rotation as a quaternion (w from the trace: turns under 180 degrees)
    qw = _math.sqrt(max(0.0, 1 + np.trace(turn))) / 2
    q = [(turn[2, 1] - turn[1, 2]) / (4 * qw), (turn[0, 2] - turn[2, 0]) / (4 * qw),
         (turn[1, 0] - turn[0, 1]) / (4 * qw), qw]  # fmt: skip
    w.nodes = [
        {"mesh": 0, "translation": [-0.6, 0, 0], "rotation": q},
        {"mesh": 1, "translation": [0.6, 0, 0], "rotation": q},
    ]
    w.save(path)


@pytest.mark.parametrize("spin", [0.0, 35.0])
def test_a_pbr_meshs_surface_normal_is_bent_by_its_normal_map(ctx, tmp_path, spin):
    """A quad whose normal map holds one texel: its surfaces' normal is the tangent frame's
    (turned by its node) of the decoded texel, xy scaled by the file's normal scale, at
    every covered pixel within half-float rounding; the quad beside it, without a map,
    keeps its geometric normal."""
    from vkenv.scenefile import load_scene
    from vkenv.transforms import rotation

    turn = rotation((1.0, 0.4, 0.2), spin)[:3, :3]
    texel, scale = (205, 80, 215), 0.7
    _normal_mapped_file(tmp_path / "quads.glb", texel, scale, turn)
    (tmp_path / "s.toml").write_text(
        "[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\nfov_y = 45\n"
        "[render]\nwidth = 64\nheight = 40\n"
        '[environment]\nsource = "sky"\nprefilter_samples = 16\n'
        '[[objects]]\nmesh = "quads.glb"\n'
    )
    sc = load_scene(tmp_path / "s.toml")
    assert [o.material.model for o in sc.objects] == ["pbr", "pbr"]
    with Renderer(sc, context=ctx, surfaces=True) as r:
        s = r.surfaces()
    m = np.array(texel) / 255.0 * 2 - 1
    m[:2] *= scale
    want = turn @ (m / np.linalg.norm(m))  # tangent +x, bitangent +y, normal +z
    flat = turn @ np.array([0.0, 0.0, 1.0])
    for k, expected in ((0, want), (1, flat)):
        on = s["object"] == k
        assert on.sum() > 150
        assert np.abs(s["normal"][on] - expected).max() < 2e-3, k
    assert np.abs(want - flat).max() > 0.2  # the map bends it far beyond the tolerance
