"""Box-projected (parallax-corrected) lookups of a local environment
(`environment.box_min`, `box_max`, `capture`): the mirror sphere and the skybox against a
CPU ray tracer that intersects each reflected ray with the box and reads the cube in the
direction the capture point sees the hit in."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import save_failure
from reference import pixel_rays, trace_sphere
from test_gpu_render import near_corner, random_faces

from vkenv import Renderer, SceneError, scene_from_dict
from vkenv.colour import linear_to_srgb, srgb_to_linear
from vkenv.cubemap import sample_cube_bilinear
from vkenv.scene import Environment

BOX = ((-3.0, -1.0, -4.0), (2.5, 3.0, 5.0))
CAPTURE = (0.4, 0.6, -0.5)
CENTER, RADIUS = (0.3, 0.2, -0.4), 0.9


def box_project(p, d, lo, hi, capture):
    """The numpy twin of frame.glsl's box_project."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.maximum((hi - p) / d, (lo - p) / d)
    t = np.nan_to_num(t, nan=np.inf, posinf=np.inf)
    far = np.maximum(np.min(t, axis=-1, keepdims=True), 0)
    return p + d * far - np.asarray(capture, float)


def room_scene(pattern, capture=CAPTURE, background=True):
    return scene_from_dict(
        {
            "camera": {"eye": [0.2, 0.8, 3.6], "target": [0.3, 0.2, -0.4], "fov_y": 60},
            "environment": {
                "source": pattern,
                "seamless": True,
                "box_min": list(BOX[0]),
                "box_max": list(BOX[1]),
                "capture": list(capture) if capture is not None else None,
                "background": background,
            },
            "render": {"width": 192, "height": 160, "samples": 1},
            "objects": [
                {
                    "shape": "sphere",
                    "segments": 256,
                    "position": list(CENTER),
                    "scale": RADIUS,
                    "material": {"model": "lod", "lod": 0},
                }
            ],
        }
    )


@pytest.mark.vulkan
@pytest.mark.parametrize(
    "transform",
    [{}, {"intensity": 0.3}, {"rotation": [90.0, 0.0, 0.0], "mirror": True}],
    ids=["plain", "dimmed", "turned-mirrored"],
)
def test_mirror_sphere_and_skybox_in_a_box_match_a_ray_tracer(render, tmp_path, transform):
    """Every lookup is the ray's exit from the box seen from the capture point: within
    2/255 of the CPU ray tracer where the mirror reads level 0, and on the skybox; dimmed,
    and with the environment's data turned a quarter and mirrored (the box stays in the
    world: the data is read at the transform of the box-projected direction)."""
    from dataclasses import replace

    from vkenv.transforms import environment_matrix

    n = 32
    pattern, faces = random_faces(tmp_path, n)
    scene = room_scene(pattern)
    scene = replace(scene, environment=replace(scene.environment, **transform))
    w, h = scene.render.width, scene.render.height
    img = render(scene)
    hit, ndv, r, _ = trace_sphere(scene.camera, w, h, CENTER, RADIUS)
    rays, eye = pixel_rays(scene.camera, w, h)
    oc = eye - np.asarray(CENTER)
    b = rays @ oc
    t = -b - np.sqrt(np.maximum(b * b - (oc @ oc - RADIUS**2), 0))
    p = eye + t[..., None] * rays
    dirs = np.where(
        hit[..., None],
        box_project(p, r, *BOX, CAPTURE),
        box_project(np.broadcast_to(eye, rays.shape), rays, *BOX, CAPTURE),
    )
    lin = srgb_to_linear(faces / 255.0) * transform.get("intensity", 1.0)
    data = dirs @ environment_matrix(scene.environment).T
    ref8 = np.round(linear_to_srgb(sample_cube_bilinear(lin, data)) * 255).astype(np.int32)
    diff = np.abs(img[..., :3].astype(np.int32) - ref8).max(axis=-1)
    core = hit & (ndv > 0.5) & ~near_corner(dirs, n)
    # where the skybox's lookup turns by more than ~0.7 texel a pixel (the floor just under
    # the capture point, seen from it at steep angles; box edges) texture() rightly reads a
    # blurred level; the reference reads level 0, so compare where the GPU does too
    unit = dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)
    turn = np.zeros(hit.shape)
    for axis in (0, 1):
        a = np.take(unit, range(unit.shape[axis] - 1), axis)
        b = np.take(unit, range(1, unit.shape[axis]), axis)
        step = np.arccos(np.clip(np.sum(a * b, axis=-1), -1, 1))
        pad = [(0, 1), (0, 0)] if axis == 0 else [(0, 0), (0, 1)]
        turn = np.maximum(turn, np.pad(step, pad, mode="edge"))
    # a texel of a face of n spans 2/n of its plane, 2 / (n (1 + s² + t²)) radians at (s, t)
    a = np.sort(np.abs(unit), axis=-1)
    texel = 2 / n / (1 + (a[..., 0] / a[..., 2]) ** 2 + (a[..., 1] / a[..., 2]) ** 2)
    sky = ~hit & ~near_corner(dirs, n) & (turn < 0.7 * texel)
    # the same bound as the distant mirror test: 8-bit bilinear weights, 8-bit re-encode
    ok = diff[core].max() <= 2 and diff[sky].max() <= 2
    if not ok:
        folder = save_failure(
            "box_projection",
            actual=img,
            expected=ref8.astype(np.uint8),
            difference=np.clip(diff * 60, 0, 255).astype(np.uint8)[..., None].repeat(3, -1),
        )
        pytest.fail(f"max diff core {diff[core].max()}, sky {diff[sky].max()}: {folder}")
    # and the correction matters here: the distant lookup differs by far more
    far_dirs = np.where(hit[..., None], r, rays) @ environment_matrix(scene.environment).T
    far = np.round(linear_to_srgb(sample_cube_bilinear(lin, far_dirs)) * 255)
    assert np.abs(far - ref8).max(axis=-1)[core].mean() > 10


@pytest.mark.vulkan
def test_every_model_reads_the_corrected_direction(ctx, tmp_path):
    """The direction AOV (what every model looks up) is the box-projected direction, and
    without a box the plain reflection: the capture point moves the lookups."""
    pattern, _ = random_faces(tmp_path, 16)
    dirs = {}
    for name, capture in (("centre", None), ("moved", CAPTURE)):
        scene = room_scene(pattern, capture)
        from dataclasses import replace

        from vkenv import Material

        with Renderer(scene, context=ctx, float_output=True) as rr:
            rr.set_materials(Material(model="direction"))
            dirs[name] = rr.render()[..., :3]
    moved = np.linalg.norm(dirs["centre"] - dirs["moved"], axis=-1)
    assert moved.max() > 0.1
    distant = replace(
        scene, environment=replace(scene.environment, box_min=None, box_max=None, capture=None)
    )
    with Renderer(distant, context=ctx, float_output=True) as rr:
        rr.set_materials(Material(model="direction"))
        plain = rr.render()[..., :3]
    assert np.linalg.norm(plain - dirs["moved"], axis=-1).max() > 0.1


@pytest.mark.parametrize(
    ("env", "message"),
    [
        ({"box_min": [0, 0, 0]}, "needs both box_min and box_max"),
        ({"box_min": [0, 0, 0], "box_max": [1, 0, 1]}, "must exceed box_min"),
        ({"box_min": [0, 0, 0], "box_max": [1, 1, 1], "capture": [2, 0.5, 0.5]}, "inside the box"),
        ({"capture": [0, 0, 0]}, "capture needs a box"),
    ],
)
def test_bad_boxes_are_named(env, message):
    with pytest.raises(SceneError, match=message):
        scene_from_dict({"environment": env})


def test_the_capture_point_defaults_to_the_box_centre():
    e = Environment(box_min=(-1, 0, -2), box_max=(3, 2, 2))
    assert e.box == ((-1, 0, -2), (3, 2, 2), (1.0, 1.0, 0.0))
    assert Environment().box is None


@pytest.mark.vulkan
def test_a_lookup_from_a_point_outside_the_box_looks_from_where_it_is(ctx):
    """A sphere that pokes out of the box through +X, seen by an eye outside the box: the
    direction every model reads (the direction AOV) is box_project's, inside the box and
    out of it (where the ray's exit lies behind the point and t is clamped at 0: the
    point looks from where it is). Nothing checked a point outside the box before."""
    center, radius = (2.2, 0.6, 0.5), 0.9  # x up to 3.1, the box's side at 2.5
    scene = scene_from_dict(
        {
            "camera": {"eye": [1.5, 1.0, 7.0], "target": list(center), "fov_y": 30},
            "environment": {"source": "sky", "size": 16, "box_min": list(BOX[0]),
                            "box_max": list(BOX[1]), "capture": list(CAPTURE)},
            "render": {"width": 96, "height": 96, "samples": 1},
            "objects": [{"shape": "sphere", "segments": 256, "position": list(center),
                         "scale": radius}],
        }
    )  # fmt: skip
    w, h = scene.render.width, scene.render.height
    with Renderer(scene, context=ctx, float_output=True) as r:
        got = r.aovs(("direction",))["direction"].astype(np.float64)
    hit, ndv, refl, rays = trace_sphere(scene.camera, w, h, center, radius)
    eye = np.asarray(scene.camera.eye, float)
    oc = eye - np.asarray(center)
    b = rays @ oc
    t = -b - np.sqrt(np.maximum(b * b - (oc @ oc - radius**2), 0))
    p = eye + t[..., None] * rays
    want = box_project(p, refl, *BOX, CAPTURE)
    want /= np.linalg.norm(want, axis=-1, keepdims=True)
    outside = hit & (ndv > 0.3) & (p[..., 0] > BOX[1][0] + 0.05)
    inside = hit & (ndv > 0.3) & (p[..., 0] < BOX[1][0] - 0.05)
    assert outside.sum() > 100 and inside.sum() > 100
    cos = np.sum(got * want, axis=-1)
    # the 256-segment sphere's normals against the exact sphere's: within half a degree
    assert cos[outside].min() > np.cos(np.radians(0.5)), cos[outside].min()
    assert cos[inside].min() > np.cos(np.radians(0.5)), cos[inside].min()
