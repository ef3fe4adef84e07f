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
