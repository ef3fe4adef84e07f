"""The clearcoat model (KHR_materials_clearcoat, vkenv/models/clearcoat.py): read from a
glTF file's extension with its textures, no coat draws the glTF material itself, a coat
in a uniform sky reflects what the split-sum layering says at every pixel's n.v, the coat
textures are read from their channels, and its truth is Mitsuba's principled clearcoat."""

from __future__ import annotations

import numpy as np
import pytest

from vkenv import Renderer
from vkenv.gltf import material_of, read_gltf
from vkenv.gltf.write import GlbWriter, Primitive
from vkenv.materials import Material
from vkenv.pbr import split_sum_table, table_lookup
from vkenv.scenefile import scene_from_dict

F0 = 0.04
EYE = np.array([0.0, 0.0, 6.0])


def sky(tmp_path, value=1.0) -> str:
    from vkenv.images import write_float

    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        write_float(tmp_path / f"{name}.exr", np.full((16, 16, 3), value, np.float32))
    return str(tmp_path / "{face}.exr")


def sphere_scene(src, material: dict, size=64):
    return scene_from_dict(
        {
            "camera": {"eye": EYE.tolist(), "target": [0, 0, 0], "fov_y": 22},
            "environment": {"source": src, "background": False},
            "render": {"width": size, "height": size, "samples": 1, "spheres": "analytic"},
            "objects": [{"shape": "sphere", "material": material}],
        }
    )


def test_a_gltf_files_clearcoat_extension_is_read_as_the_clearcoat_model(tmp_path):
    w = GlbWriter()
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
    attrs = {"POSITION": pos, "NORMAL": np.tile([0, 0, 1.0], (4, 1)), "TEXCOORD_0": uv}
    w.meshes.append([Primitive(attrs, np.array([[0, 1, 2], [0, 2, 3]]), 0)])
    w.images += [np.full((2, 2, 4), 200, np.uint8), np.full((2, 2, 4), 128, np.uint8)]
    coat = {
        "clearcoatFactor": 0.7,
        "clearcoatRoughnessFactor": 0.25,
        "clearcoatTexture": {"index": 0},
        "clearcoatNormalTexture": {"index": 1, "scale": 0.5},
    }
    w.materials.append(
        {
            "pbrMetallicRoughness": {"metallicFactor": 0.0},
            "extensions": {"KHR_materials_clearcoat": coat, "KHR_materials_sheen": {}},
        }
    )
    w.nodes = [{"mesh": 0}]
    w.save(tmp_path / "coat.glb")
    (m,) = read_gltf(tmp_path / "coat.glb").materials
    assert m.model == "clearcoat" and set(m.extra_maps) == {"clearcoat", "clearcoat_normal"}
    assert any("KHR_materials_sheen ignored" in n for n in m.notes)
    assert not any("clearcoat" in n for n in m.notes)
    mat = material_of(m)
    assert (mat.model, mat.clearcoat, mat.clearcoat_roughness) == ("clearcoat", 0.7, 0.25)
    assert (mat.clearcoat_normal_scale, mat.metallic) == (0.5, 0.0)


def test_no_coat_draws_the_gltf_material_itself(ctx, tmp_path):
    """clearcoat 0: the same floats as the pbr model, whatever the coat's roughness; and a
    renderer of the pbr model takes the clearcoat model as new materials."""
    base = {"base_colour": [0.8, 0.3, 0.1], "metallic": 0.4, "roughness": 0.35}
    src = sky(tmp_path, 0.7)
    with Renderer(sphere_scene(src, {"model": "pbr", **base}), context=ctx,
                  float_output=True) as r:  # fmt: skip
        plain = r.render()
        r.set_materials(Material(model="clearcoat", clearcoat_roughness=0.6, **base))
        swapped = r.render()
        r.set_materials(Material(model="clearcoat", clearcoat=1.0, **base))
        coated = r.render()
    assert np.array_equal(plain, swapped)
    assert np.abs(coated - plain).max() > 0.02  # the coat is drawn where it is asked for


def _n_dot_v(surfaces) -> tuple[np.ndarray, np.ndarray]:
    """Each covered pixel's n.v on the unit sphere at the origin, and the mask."""
    n = surfaces["normal"].astype(np.float64)
    inside = surfaces["object"] == 0
    v = EYE - n  # the point is the normal
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    return np.sum(n * v, -1), inside


@pytest.mark.parametrize("coat", [(1.0, 0.0), (0.8, 0.5), (0.5, 1.0)])
def test_a_coat_in_a_uniform_sky_reflects_the_split_sum_layering(ctx, tmp_path, coat):
    """A white metal (a white furnace: 1 at every pixel) under a coat of strength f and
    roughness r reflects 1 - f F(n.v) + f (0.04 A + B)(n.v, r): the base dimmed by the
    coat's Fresnel, the coat's own lobe added (A, B the split-sum table's, read as the
    shader reads it), within half-float rounding at every pixel of n.v above 0.15; a
    smooth coat over it stays white."""
    f, rough = coat
    material = {"model": "clearcoat", "base_colour": [1, 1, 1], "metallic": 1.0,
                "roughness": 0.3, "clearcoat": f, "clearcoat_roughness": rough}  # fmt: skip
    with Renderer(sphere_scene(sky(tmp_path), material), context=ctx, float_output=True,
                  surfaces=True) as r:  # fmt: skip
        img = r.render()[..., :3].astype(np.float64)
        s = r.surfaces()
    nv, inside = _n_dot_v(s)
    keep = inside & (nv > 0.15)
    assert keep.sum() > 1500
    ab = table_lookup(split_sum_table(), nv[keep], np.full(keep.sum(), rough))
    fresnel = F0 + (1 - F0) * (1 - nv[keep]) ** 5
    want = 1 - f * fresnel + f * (F0 * ab[..., 0] + ab[..., 1])
    err = np.abs(img[keep] - want[:, None])
    assert err.max() < 3e-3, err.max()
    if rough == 0.0:
        assert np.abs(img[keep] - 1).max() < 3e-3


def _coated_plane(tmp_path, texels, coat: dict, name: str):
    w = GlbWriter()
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
    attrs = {"POSITION": pos, "NORMAL": np.tile([0, 0, 1.0], (4, 1)), "TEXCOORD_0": uv}
    w.meshes.append([Primitive(attrs, np.array([[0, 1, 2], [0, 2, 3]]), 0)])
    if texels is not None:
        w.images.append(texels)
    w.materials.append(
        {
            "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0,
                                     "roughnessFactor": 1.0},
            "extensions": {"KHR_materials_clearcoat": coat},
        }
    )  # fmt: skip
    w.nodes = [{"mesh": 0}]
    w.save(tmp_path / name)


def _render_plane(ctx, tmp_path, name):
    scene = scene_from_dict(
        {
            # seen at 70 degrees from its normal: the coat's Fresnel is large there
            "camera": {"eye": [0, -5.6, 2.05], "target": [0, 0, 0], "fov_y": 8},
            "environment": {"source": sky(tmp_path), "background": False},
            "render": {"width": 48, "height": 48, "samples": 1},
            "objects": [{"mesh": name}],
        },
        base_dir=tmp_path,
    )
    with Renderer(scene, context=ctx, float_output=True) as r:
        return r.render()[16:32, 16:32, :3].astype(np.float64)


@pytest.mark.parametrize(
    ("slot", "factor", "channel"),
    [("clearcoatTexture", "clearcoatFactor", 0),
     ("clearcoatRoughnessTexture", "clearcoatRoughnessFactor", 1)],
)  # fmt: skip
def test_the_coat_textures_are_read_from_their_channels(ctx, tmp_path, slot, factor, channel):
    """A coat texture whose read channel holds 128 and the others other values renders as
    the plain factor 128/255 (strength: red; roughness: green), and not as the factor 1."""
    texels = np.zeros((4, 4, 4), np.uint8)
    texels[..., :3] = [30, 200, 90]
    texels[..., channel] = 128
    texels[..., 3] = 255
    other = {"clearcoatFactor": 1.0, "clearcoatRoughnessFactor": 1.0}
    _coated_plane(tmp_path, texels, {**other, factor: 1.0, slot: {"index": 0}}, "tex.glb")
    _coated_plane(tmp_path, None, {**other, factor: 128 / 255}, "plain.glb")
    _coated_plane(tmp_path, None, {**other, factor: 1.0}, "full.glb")
    textured, plain, full = (_render_plane(ctx, tmp_path, n) for n in
                             ("tex.glb", "plain.glb", "full.glb"))  # fmt: skip
    assert np.abs(textured - plain).max() < 2e-4
    assert np.abs(textured - full).max() > 4e-3


def test_the_coats_truth_is_mitsubas_principled_clearcoat():
    from vkenv.truth import _bsdf

    b = _bsdf(Material(model="clearcoat", clearcoat=0.7, clearcoat_roughness=0.25))
    assert b["type"] == "principled" and b["clearcoat"] == pytest.approx(4 * 0.7)
    assert b["clearcoat_gloss"] == pytest.approx((0.1 - 0.0625) / 0.099)
    rough = _bsdf(Material(model="clearcoat", clearcoat=1.0, clearcoat_roughness=0.6))
    assert rough["clearcoat_gloss"] == 0.0  # past what Mitsuba's coat can be
