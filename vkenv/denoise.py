"""A traced picture through Intel Open Image Denoise (OIDN), the denoiser a user would pick.

OIDN (the ``pyoidn`` binding, the ``denoise`` extra) runs on the CPU with the picture's
linear HDR colour and two guides the raster gives exactly, with no noise: each pixel's
albedo (the material's own colour, `vkenv.models.MaterialModel.albedo`, read through the
object AOV) and its world-space normal. Only pixels an object covers are replaced; the
environment's pixels are the renderer's own bytes. The result is biased (a denoiser trades
noise for blur: docs/traced.md has the figures against the path tracer), so the accuracy
reports never use it: it is a picture to look at, `vkenv render --denoise`.

Thread safety: ``pyoidn`` keeps one process-wide filter and serialises calls to it, so
`denoise` may be called from several threads (they take turns).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import SceneError, optional
from .scene import Scene

# the AOVs the denoiser is guided by (`vkenv.renderer.Renderer.aovs`)
GUIDES = ("alpha", "normal", "object")


def albedo_image(scene: Scene, objects: np.ndarray) -> np.ndarray:
    """(H, W, 3) float32: each pixel's material colour from the object AOV (``objects``:
    the object's number, -1 where none), 0 where no object is."""
    from .materials import MATERIAL_MODELS

    colours = np.zeros((len(scene.objects) + 1, 3), np.float32)  # the last: no object
    for i, o in enumerate(scene.objects):
        m = o.material
        colours[i] = np.clip(MATERIAL_MODELS[m.model].albedo(m), 0.0, 1.0)
    index = np.rint(objects).astype(np.int64)
    index = np.where((index >= 0) & (index < len(scene.objects)), index, len(scene.objects))
    return colours[index]


def denoise(picture: np.ndarray, scene: Scene, guides: dict[str, np.ndarray]) -> np.ndarray:
    """``picture`` (H, W, 3 or 4 linear float, exposed) denoised where an object covers
    a pixel (``guides``: the `GUIDES` AOVs of the same frame); elsewhere, and the alpha
    channel, as given. Same type as ``picture`` (a `vkenv.pictures.Picture` keeps its tone
    map)."""
    oidn = optional("pyoidn", "denoise", "denoising (--denoise)")
    missing = [g for g in GUIDES if g not in guides]
    if missing:
        raise SceneError(f"denoise: the guides {', '.join(missing)} are missing")
    h, w = picture.shape[:2]
    if guides["object"].shape != (h, w):
        raise SceneError(
            f"denoise: the guides are {guides['object'].shape[1]}x{guides['object'].shape[0]}"
            f", the picture {w}x{h}"
        )
    colour = np.ascontiguousarray(np.nan_to_num(np.asarray(picture)[..., :3]), np.float32)
    colour = np.maximum(colour, 0.0)
    albedo = albedo_image(scene, guides["object"])
    normal = np.ascontiguousarray(np.clip(guides["normal"], -1.0, 1.0), np.float32)
    out = oidn.denoise(colour, albedo, normal, hdr=True, clean_aux=True)
    covered = (guides["alpha"] > 0)[..., None]
    result = picture.copy()
    result[..., :3] = np.where(covered, out, np.asarray(picture)[..., :3])
    return result


def denoised(renderer: Any, camera: Any = None) -> np.ndarray:
    """One frame of ``renderer`` (made with ``float_output=True``) from ``camera``,
    denoised: its picture and its guides rendered, then `denoise`."""
    if not renderer.float_output:
        raise SceneError("denoise: needs a renderer made with float_output=True")
    optional("pyoidn", "denoise", "denoising (--denoise)")  # before the frame's work
    picture = renderer.render(camera)
    guides = renderer.aovs(GUIDES, camera)
    return denoise(picture, renderer.scene, guides)
