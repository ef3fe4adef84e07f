"""The dataset's manifests: a ``transforms.json`` a variant, in the layout nerfstudio and
instant-ngp read (intrinsics, each frame's camera-to-world matrix with the camera looking
down its -Z, +Y up, its depth and mask files, instant-ngp's box), and with several
variants an index (``variants.json``) of which folder holds which.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import SceneError
from .dataset import Box, ngp_box, variant_boxes
from .sweep import Sweep

MANIFEST = "transforms.json"
INDEX = "variants.json"


def manifests(sweep: Sweep, boxes: list[Box | None] | None = None) -> dict[str, dict]:
    """Every manifest of the dataset, by its path in the output folder (``boxes``: the
    variants' `variant_boxes`, made here if not given)."""
    boxes = variant_boxes(sweep) if boxes is None else boxes
    out = {
        (f"{sub}/{MANIFEST}" if sub else MANIFEST): manifest(sweep, v, boxes[v])
        for v, sub in enumerate(sweep.folders())
    }
    if len(sweep.scenes) > 1:
        counts = np.bincount([f.variant for f in sweep.frames], minlength=len(sweep.scenes))
        out[INDEX] = {
            "variants": [
                {"folder": sub, "frames": int(counts[v]), **sweep.variants[v]}
                for v, sub in enumerate(sweep.folders())
            ]
        }
    return out


def manifest(sweep: Sweep, variant: int, box: Box | None) -> dict:
    """The ``transforms.json`` of one variant's frames: the intrinsics (shared when every
    frame has the same field of view, else each frame's), the variant's environment,
    material and shape, and each frame's files and camera-to-world matrix (``box``: its
    objects' `variant_boxes` entry)."""
    from ..transforms import look_at

    scene = sweep.scenes[variant]
    w, h = scene.render.width, scene.render.height
    mine = [f for f in sweep.frames if f.variant == variant]
    shared = len({f.camera.fov_y for f in mine}) == 1
    opts = sweep.dataset
    frames = []
    for f in mine:
        c = f.camera
        entry: dict[str, Any] = {
            "file_path": f"{f.name}.png",
            "transform_matrix": np.linalg.inv(look_at(c.eye, c.target, c.up)).tolist(),
            "fov_y": c.fov_y,
        }
        if not shared:
            entry.update(_intrinsics(w, h, c.fov_y))
        if opts.depth:  # nerfstudio's key and instant-ngp's, the same file
            depth = f"{f.name}.depth.{opts.depth}"
            entry.update(depth_file_path=depth, depth_path=depth)
        if opts.mask:
            entry["mask_path"] = f"{f.name}.mask.png"
        if sweep.aovs:
            entry["aov_path"] = f"{f.name}.exr"
        frames.append(entry)
    out: dict[str, Any] = {"camera_model": "OPENCV", "k1": 0.0, "k2": 0.0, "p1": 0.0, "p2": 0.0}
    out.update(_intrinsics(w, h, mine[0].camera.fov_y) if shared else {"w": w, "h": h})
    out.update(ngp_box(scene, box, opts))
    if opts.depth:
        # stored value × this = scene units: instant-ngp's name, and nerfstudio's option
        # (its dataparser's --depth-unit-scale-factor, 0.001 by default)
        out.update(integer_depth_scale=opts.depth_unit, depth_unit_scale_factor=opts.depth_unit)
    out["variant"] = sweep.variants[variant]
    out["aovs"] = list(sweep.aovs)
    out["frames"] = frames
    return out


def _intrinsics(w: int, h: int, fov_y: float) -> dict[str, Any]:
    """A pinhole camera of vertical field of view ``fov_y`` degrees, square pixels, the
    principal point at the picture's centre (pixel centres at half-integers)."""
    fl = (h / 2) / math.tan(math.radians(fov_y) / 2)
    return {
        "w": w,
        "h": h,
        "fl_x": fl,
        "fl_y": fl,
        "cx": w / 2,
        "cy": h / 2,
        "camera_angle_x": 2 * math.atan((w / 2) / fl),
        "camera_angle_y": math.radians(fov_y),
    }


def _intrinsics_check(sweep: Sweep) -> None:
    sizes = {(s.render.width, s.render.height) for s in sweep.scenes}
    if len(sizes) > 1:
        raise SceneError(f"{sweep.origin}: its variants render different sizes {sorted(sizes)}")
