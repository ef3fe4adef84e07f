"""CPU reference renders for the GPU tests: an analytically ray-traced sphere with exact
normals, reading the cube map with the same bilinear lookup as the GPU (vkenv.cubemap)."""

from __future__ import annotations

import numpy as np

from vkenv.cubemap import reflect, sample_cube_bilinear
from vkenv.scene import Camera
from vkenv.transforms import look_at, perspective


def pixel_rays(camera: Camera, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """World-space unit ray direction through every pixel centre: (H, W, 3), and the eye."""
    view = look_at(camera.eye, camera.target, camera.up)
    proj = perspective(camera.fov_y, width / height, camera.near, camera.far)
    j, i = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    ndc = np.stack([j / width * 2 - 1, i / height * 2 - 1, np.ones_like(i), np.ones_like(i)], -1)
    p = ndc @ np.linalg.inv(proj).T
    d = p[..., :3] / p[..., 3:]
    d = d @ np.linalg.inv(view)[:3, :3].T
    return d / np.linalg.norm(d, axis=-1, keepdims=True), np.asarray(camera.eye, float)


def trace_sphere(camera: Camera, width: int, height: int, center, radius: float):
    """Per pixel: hit mask, cos(angle between normal and view), reflected direction, ray."""
    d, eye = pixel_rays(camera, width, height)
    oc = eye - np.asarray(center, float)
    b = d @ oc
    disc = b * b - (oc @ oc - radius * radius)
    hit = disc > 0
    t = -b - np.sqrt(np.where(hit, disc, 0))
    p = eye + t[..., None] * d
    n = (p - np.asarray(center, float)) / radius
    r = reflect(d, n)
    n_dot_v = -np.sum(n * d, axis=-1)
    return hit, np.where(hit, n_dot_v, 0), r, d


def trace_ellipsoid(camera: Camera, width: int, height: int, model: np.ndarray):
    """The unit sphere placed by ``model`` (an ellipsoid), traced through every pixel
    centre in float64: how far each centre lies inside the silhouette (in pixels, < 0
    outside), and where its ray meets the surface the view-space depth and the world
    normal."""
    d, eye = pixel_rays(camera, width, height)
    inv = np.linalg.inv(model)
    o = inv[:3, :3] @ eye + inv[:3, 3]
    dd = d @ inv[:3, :3].T
    a = np.sum(dd * dd, axis=-1)
    tc = -(dd @ o) / a
    q = o + tc[..., None] * dd
    h2 = 1 - np.sum(q * q, axis=-1)  # > 0 where the ray meets the sphere
    gy, gx = np.gradient(h2)
    inside = h2 / np.hypot(gx, gy)
    t = tc - np.sqrt(np.maximum(h2, 0) / a)
    forward = -look_at(camera.eye, camera.target, camera.up)[2, :3]
    depth = (t[..., None] * d) @ forward
    n = (o + t[..., None] * dd) @ inv[:3, :3]
    return inside, depth, n / np.linalg.norm(n, axis=-1, keepdims=True)


def mirror_sphere(
    camera: Camera,
    width: int,
    height: int,
    faces_linear: np.ndarray,
    center=(0, 0, 0),
    radius: float = 1.0,
    kr=(1, 1, 1),
):
    """Linear RGB of a mirror sphere over the skybox, both read at one cube level."""
    hit, ndv, r, d = trace_sphere(camera, width, height, center, radius)
    dirs = np.where(hit[..., None], r, d)
    rgb = sample_cube_bilinear(faces_linear[..., :3], dirs)
    rgb = np.where(hit[..., None], rgb * np.asarray(kr, float), rgb)
    return rgb, hit, ndv
