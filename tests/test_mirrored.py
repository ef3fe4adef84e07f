"""An object whose model matrix mirrors (a negative scale) turns its triangles' winding: its
pipelines take its front faces as clockwise, so culling keeps its outside and
gl_FrontFacing is true there, and the triangles traced rays hit are wound back
(`vkenv.trace.world_winding`: their geometric normal outward, the acceleration
structures' barycentrics the same). A mirrored sphere, cube or torus (each its own mirror
image in x) renders as the unmirrored one, in the picture, in the dynamic maps' faces, in
the surfaces, in another's traced reflection and through the OpenGL backend; before, its
outside was culled and its inside drawn (160 levels off on 803 of 3072 pixels), and its
traced hits were shaded as back faces (up to 162 levels off where a sphere reflects it)."""

from __future__ import annotations

import numpy as np
import pytest

from vkenv import Renderer
from vkenv.scenefile import scene_from_dict


def _scene(shape, scale, spheres="mesh", samples=1, bounces=0):
    objects = [{"shape": shape, "scale": scale, "material": {"model": "mirror"}}]
    if bounces:
        objects.append({"shape": "cube", "position": [0, -1.4, 0], "scale": [3, 0.2, 3],
                        "material": {"model": "mirror"}})  # fmt: skip
    return scene_from_dict(
        {
            "camera": {"eye": [0.5, 0.8, 3.2]},
            "render": {"width": 64, "height": 48, "samples": samples, "spheres": spheres,
                       "bounces": bounces, "probe_size": 16},
            "environment": {"source": "sky", "size": 64},
            "objects": objects,
        }
    )  # fmt: skip


def _close(a, b, shape):
    """The same picture: within a level of rounding for the sphere and the cube, whose
    meshes are their own mirror images (the picture alone: the same bytes; with dynamic
    maps or through OpenGL: 1 level); the torus's tessellation is not quite (measured: a
    few silhouette pixels up to 23 levels apart, 0.05 on the mean)."""
    d = np.abs(np.asarray(a, np.int64) - np.asarray(b, np.int64))[..., :3]
    if shape == "torus":
        assert d.mean() < 0.1 and (d > 8).mean() < 0.005, (d.max(), d.mean())
    else:
        assert d.max() <= 1, d.max()


@pytest.mark.parametrize(
    ("shape", "spheres", "samples", "bounces"),
    [
        ("sphere", "mesh", 1, 0),
        ("cube", "mesh", 4, 0),
        ("torus", "mesh", 1, 0),
        ("sphere", "analytic", 4, 0),
        ("sphere", "mesh", 1, 1),  # the dynamic maps' faces too
    ],
)
def test_a_mirrored_object_renders_as_its_own_mirror_image(ctx, shape, spheres, samples, bounces):
    pictures = []
    for scale in ([1, 1, 1], [-1, 1, 1]):
        with Renderer(_scene(shape, scale, spheres, samples, bounces), context=ctx) as r:
            assert r.prepared.objects[0].mirrored == (scale[0] < 0)
            pictures.append(r.render())
    _close(*pictures, shape)


def test_a_mirrored_objects_surfaces_face_the_eye(ctx):
    with Renderer(_scene("sphere", [-1, 1, 1]), context=ctx, surfaces=True) as r:
        s = r.surfaces()
    on = s["object"] == 0
    assert on.sum() > 300 and np.all(s["front"][on] == 1.0)


@pytest.mark.opengl
def test_the_opengl_backend_keeps_a_mirrored_objects_outside(ctx):
    """Both OpenGL pictures, mirrored and not, against Vulkan's unmirrored one (the two
    backends agree on these scenes within a level: 1e-4 on the mean)."""
    from vkenv.gl import GLRenderer

    for shape in ("sphere", "torus"):
        with Renderer(_scene(shape, [1, 1, 1]), context=ctx) as r:
            vulkan = r.render()
        for scale in ([1, 1, 1], [-1, 1, 1]):
            with GLRenderer(_scene(shape, scale)) as r:
                _close(vulkan, r.render(), shape)


@pytest.mark.parametrize("traversal", ["bvh", "ray-query"])
def test_a_mirrored_object_is_hit_as_the_unmirrored_one(ctx, traversal):
    """Two mirror spheres reflecting each other, traced (two bounces): both scaled by
    [-1, 1, 1] against both unmirrored."""
    if traversal == "ray-query" and not ctx.info.ray_query:
        pytest.skip("the device has no ray queries (VK_KHR_ray_query)")
    pictures = []
    for scale in ([1, 1, 1], [-1, 1, 1]):
        sc = scene_from_dict(
            {
                "camera": {"eye": [0.0, 0.8, 4.0]},
                "render": {"width": 80, "height": 60, "samples": 1, "reflections": "traced",
                           "bounces": 2, "traversal": traversal},
                "environment": {"source": "sky", "size": 64},
                "objects": [
                    {"position": [-0.9, 0, 0], "scale": scale, "material": {"model": "mirror"}},
                    {"position": [0.9, 0, 0], "scale": scale, "material": {"model": "mirror"}},
                ],
            }
        )  # fmt: skip
        with Renderer(sc, context=ctx) as r:
            pictures.append(r.render())
    _close(*pictures, "sphere")
