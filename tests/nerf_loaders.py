"""Two NeRF trainers' readings of a ``transforms.json``, written from their documented
conventions (docs/batch.md says which), for testing that a vkenv dataset loads as it is:

- nerfstudio's ``nerfstudio-data`` parser: intrinsics at the top or in every frame,
  ``camera_model`` one of its names, ``file_path`` / ``depth_file_path`` / ``mask_path``
  relative to the manifest's folder (depth and mask on every frame or on none), depth a
  16-bit image or ``.npy`` times its ``depth_unit_scale_factor`` option (0.001 unless
  given), a mask true where non-zero, one channel; OpenGL cameras, rays through pixel
  centres, depth along the camera's axis.
- instant-ngp: a folder means every ``.json`` in it that has frames; ``aabb_scale`` a
  power of two up to 128, a point ``p`` lands at ``p * scale + offset`` (defaults 0.33 and
  0.5) and is trained on inside the cube of side ``aabb_scale`` about (0.5, 0.5, 0.5);
  ``depth_path`` times ``integer_depth_scale`` is the depth in scene units.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

NERFSTUDIO_CAMERA_MODELS = ("PERSPECTIVE", "PINHOLE", "SIMPLE_PINHOLE", "SIMPLE_RADIAL",
                            "RADIAL", "OPENCV", "OPENCV_FISHEYE", "EQUIRECTANGULAR")  # fmt: skip
INTRINSICS = ("fl_x", "fl_y", "cx", "cy", "w", "h")


@dataclass
class View:
    """One frame as a trainer has it."""

    image: np.ndarray
    c2w: np.ndarray  # 4x4, OpenGL camera
    intrinsics: dict
    depth: np.ndarray | None  # scene units, 0 where unknown
    mask: np.ndarray | None  # bool

    def points(self, where: np.ndarray) -> np.ndarray:
        """The world points the depth puts at the pixels ``where`` (a bool picture)."""
        k = self.intrinsics
        v, u = np.nonzero(where)
        d_cam = np.stack(
            [(u + 0.5 - k["cx"]) / k["fl_x"], -(v + 0.5 - k["cy"]) / k["fl_y"], -np.ones(u.size)]
        )
        d = self.c2w[:3, :3] @ d_cam  # its component along the view axis is 1
        return (self.c2w[:3, 3:4] + d * self.depth[v, u]).T


def nerfstudio_views(path: Path, depth_unit_scale_factor: float = 1e-3) -> list[View]:
    """The frames of ``path`` (a manifest, or a folder holding ``transforms.json``) as
    nerfstudio's parser reads them."""
    if path.is_dir():
        path = path / "transforms.json"
    meta = json.loads(path.read_text())
    base = path.parent
    assert meta.get("camera_model", "OPENCV") in NERFSTUDIO_CAMERA_MODELS, meta["camera_model"]
    assert all(meta.get(k, 0.0) == 0.0 for k in ("k1", "k2", "k3", "k4", "p1", "p2"))
    frames = meta["frames"]
    for key in ("depth_file_path", "mask_path"):
        have = sum(key in f for f in frames)
        assert have in (0, len(frames)), f"{key} on {have} of {len(frames)} frames"
    views = []
    for f in frames:
        k = {n: meta[n] if n in meta else f[n] for n in INTRINSICS}  # per frame if not shared
        image = np.asarray(Image.open(base / f["file_path"]))
        assert image.shape[:2] == (k["h"], k["w"])
        depth = mask = None
        if "depth_file_path" in f:
            p = base / f["depth_file_path"]
            raw = np.load(p) if p.suffix == ".npy" else np.asarray(Image.open(p))
            depth = raw.astype(np.float32) * depth_unit_scale_factor
        if "mask_path" in f:
            m = np.asarray(Image.open(base / f["mask_path"]))
            assert m.ndim == 2, "the mask image should have 1 channel"
            mask = m.astype(bool)
        views.append(View(image, np.array(f["transform_matrix"]), k, depth, mask))
    return views


def ngp_manifests(path: Path) -> list[dict]:
    """What instant-ngp loads from ``path``: a manifest, or every manifest with frames in
    a folder (it loads them all as one dataset)."""
    files = sorted(path.glob("*.json")) if path.is_dir() else [path]
    metas = [json.loads(p.read_text()) for p in files]
    return [m for m in metas if isinstance(m.get("frames"), list)]


def ngp_inside(meta: dict, points: np.ndarray) -> np.ndarray:
    """Which world ``points`` instant-ngp trains on: inside its box (per point), and the
    largest distance from the box's centre in units of its half side."""
    aabb = meta.get("aabb_scale", 1)
    assert aabb in (1, 2, 4, 8, 16, 32, 64, 128), aabb
    p = points * meta.get("scale", 0.33) + np.asarray(meta.get("offset", 0.5))
    return np.abs(p - 0.5).max(axis=1) / (aabb / 2)


def ngp_depth(meta: dict, frame: dict, base: Path) -> np.ndarray:
    """A frame's depth in scene units as instant-ngp reads it."""
    raw = np.asarray(Image.open(base / frame["depth_path"]))
    return raw.astype(np.float64) * meta["integer_depth_scale"]
