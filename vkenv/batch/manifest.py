"""The dataset's manifest (``transforms.json``): intrinsics and each frame's camera-to-world
matrix in the convention NeRF datasets use (the camera looking down its -Z, +Y up).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import SceneError
from .sweep import Sweep

MANIFEST = "transforms.json"


def manifest(sweep: Sweep) -> dict:
    """``transforms.json``: the intrinsics (every variant renders the same picture size)
    and each frame's file, camera-to-world matrix and variant."""
    from ..transforms import look_at

    r = sweep.scenes[0].render
    w, h = r.width, r.height
    frames = []
    fovs = set()
    for f in sweep.frames:
        c = f.camera
        fovs.add(c.fov_y)
        entry = {
            "file_path": f"{f.name}.png",
            "transform_matrix": np.linalg.inv(look_at(c.eye, c.target, c.up)).tolist(),
            "fov_y": c.fov_y,
            **sweep.variants[f.variant],
        }
        if sweep.aovs:
            entry["aov_path"] = f"{f.name}.exr"
        frames.append(entry)
    fov_y = math.radians(frames[0]["fov_y"]) if len(fovs) == 1 else None
    out: dict[str, Any] = {"w": w, "h": h, "cx": w / 2, "cy": h / 2}
    if fov_y is not None:  # one field of view: the shared intrinsics NeRF loaders read
        fl = (h / 2) / math.tan(fov_y / 2)
        out.update(
            camera_angle_y=fov_y,
            camera_angle_x=2 * math.atan((w / 2) / fl),
            fl_x=fl,
            fl_y=fl,
        )
    out["aovs"] = list(sweep.aovs)
    out["frames"] = frames
    return out


def _intrinsics_check(sweep: Sweep) -> None:
    sizes = {(s.render.width, s.render.height) for s in sweep.scenes}
    if len(sizes) > 1:
        raise SceneError(f"{sweep.origin}: its variants render different sizes {sorted(sizes)}")
