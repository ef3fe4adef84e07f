"""Traced rays through a glTF surface's maps. Where a normal map turns the surface, the
metal-rough BRDF is one-sided,
as the path tracer's. A direction drawn into the surface (below the triangle's own plane)
ends the path, since the surface blocks it, and a shading normal turned away from the
viewer reflects nothing. Bent back to the viewer and lifted above the plane, the shipped
tiles' bevels were 8.9% brighter than their truth (docs/scene-gltf.md). And each of a
pixel's paths reads the maps where it starts, so that they are filtered over the pixel
as the path tracer's film filters them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import interior, plane_glb

from vkenv import scene_from_dict
from vkenv.renderer import Renderer
from vkenv.scene import Scene

# the camera looks down at the plane (facing +z) from 45 degrees on the +x side
VIEW_DEG = 45.0


def tilted_plane_glb(path, tilt_deg: float, coat: bool = False) -> str:
    """A white mirror-metal plane (roughness 0) facing +z, 2 x 2, whose normal map is
    one texel tilting its normal by ``tilt_deg`` about y, towards -x (away from the
    camera) where positive; ``coat``: the map is instead its clear coat's (strength 1,
    roughness 0), over a flat base. Its tangents come from its uv: +u is +x."""
    tex = np.empty((4, 4, 4), np.uint8)
    tex[..., :3], tex[..., 3] = tilt_texel(tilt_deg), 255
    material: dict = {"pbrMetallicRoughness": {"roughnessFactor": 0.0, "metallicFactor": 1.0}}
    if coat:
        ext = {"clearcoatFactor": 1.0, "clearcoatRoughnessFactor": 0.0,
               "clearcoatNormalTexture": {"index": 0}}  # fmt: skip
        material["extensions"] = {"KHR_materials_clearcoat": ext}
    else:
        material["normalTexture"] = {"index": 0}
    return str(plane_glb(path, material, (tex,)))


def tilt_texel(tilt_deg: float) -> np.ndarray:
    """The normal map's texel (rgb) tilting +z by ``tilt_deg`` about y, towards -x."""
    t = math.radians(tilt_deg)
    return np.round((np.array([-math.sin(t), 0.0, math.cos(t)]) + 1.0) * 127.5).astype(np.uint8)


def schlick(cos: np.ndarray) -> np.ndarray:
    """The coat's Fresnel (F0 0.04) at cosine ``cos``."""
    return 0.04 + 0.96 * (1.0 - cos) ** 5


def plane_in_furnace(white: str, mesh: str, view_deg: float = VIEW_DEG, passes: int = 1) -> Scene:
    """The plane with its file's material seen from ``view_deg`` off its normal on the +x
    side, traced (one bounce, 64 paths x ``passes``) in light 1."""
    a = math.radians(view_deg)
    return scene_from_dict(
        {
            "camera": {"eye": [3 * math.sin(a), 0, 3 * math.cos(a)], "target": [0, 0, 0],
                       "fov_y": 20},
            "environment": {"source": white},
            "render": {"width": 32, "height": 24, "samples": 1, "reflections": "traced",
                       "bounces": 1, "trace_samples": 64, "accumulate": passes},
            "objects": [{"mesh": mesh}],
        }
    )  # fmt: skip


@pytest.mark.parametrize(
    "tilt",
    [
        -30.0,  # towards the camera: the mirror direction stays above the plane
        30.0,  # away: the mirror direction goes into the surface
        60.0,  # further: the shading normal faces away from the camera
    ],
)
@pytest.mark.parametrize("coat", [False, True])
def test_a_traced_normal_map_is_one_sided_as_the_path_tracers(ctx, white, tmp_path, tilt, coat):
    """A white mirror metal in light 1 shows 1 where its bent normal sends the view's
    reflection above the plane. It shows 0 where the reflection goes into the surface
    (the path tracer's surface blocks it) and where the bent normal faces away (its BRDF
    is one-sided). Lifted above the plane, or bent back to the viewer, those pixels were
    1 (measured: exactly 1 at both tilts). Under a clear coat whose own map tilts, over
    a flat base, the base's reflection (1) is dimmed by 1 - F(n_c.v) and the coat's
    lobe adds F(n_c.v) where its reflection stays above the plane (1 in all), nothing
    where it goes below (1 - F), and where the coat faces away it dims all of the base
    (F at grazing is 1) and adds nothing (0)."""
    from vkenv.accuracy.measure import view_rays

    scene = plane_in_furnace(white, tilted_plane_glb(tmp_path / "plane.glb", tilt, coat))
    with Renderer(scene, context=ctx, float_output=True) as r:
        assert 0 in r.prepared.traced.traced, r.prepared.traced.why
        img = r.render()[..., :3]
        shown = interior(r.aovs(("object",))["object"] == 0)
    assert shown.mean() > 0.5, shown.mean()
    n = tilt_texel(tilt) / 255.0 * 2.0 - 1.0  # as the map reads: its 8 bits move F
    nv = -view_rays(scene)[shown] @ (n / np.linalg.norm(n))
    want = {-30.0: np.ones_like(nv), 30.0: np.zeros_like(nv), 60.0: np.zeros_like(nv)}[tilt]
    if coat and tilt == 30.0:
        want = 1.0 - schlick(nv)
    v = img[shown].astype(np.float64)
    # measured: the means within 5e-4, pixels within 0.035 (the paths' noise, the coat's
    # lobe choice) and 0 within 6e-4 (the lobes' tails above the plane; F at grazing)
    assert abs(v.mean() - want.mean()) < 2e-3, (tilt, v.mean(), want.mean())
    assert np.abs(v - want[:, None]).max() < 0.06, (tilt, v.min(), v.max())


def test_a_pixels_paths_read_its_textures_where_each_starts(ctx, white, tmp_path):
    """A mirror-metal plane seen head-on in light 1 shows its base colour (F0 at n.v = 1).
    A fine checker of black and white texels (about 4 to a pixel's side) then averages
    to 0.5 in every pixel, its paths spread over the pixel (measured: pixels 0.491-0.510,
    their spread 0.003). Read at the pixel's centre for all its paths, the pixels were
    the texture's bilinear value there: 0.30-0.70, their spread 0.096."""
    n = 256
    check = ((np.arange(n)[:, None] + np.arange(n)[None, :]) % 2 * 255).astype(np.uint8)
    tex = np.stack([check, check, check, np.full_like(check, 255)], -1)
    material = {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                         "roughnessFactor": 0.0}}  # fmt: skip
    plane_glb(tmp_path / "checker.glb", material, (tex,))
    scene = plane_in_furnace(white, str(tmp_path / "checker.glb"), view_deg=0.0, passes=4)
    with Renderer(scene, context=ctx, float_output=True) as r:
        img = r.render()[..., :3]
        shown = interior(r.aovs(("object",))["object"] == 0)
    v = img[shown].mean(-1)
    assert abs(v.mean() - 0.5) < 0.02, v.mean()
    assert v.std() < 0.06 and np.abs(v - 0.5).max() < 0.15, (v.std(), v.min(), v.max())
