"""Scene -> backend-neutral host data: meshes, per-object parameters, frame matrices and the
choices (tone map, lod clamping) every renderer makes the same way.

The Vulkan renderer and the OpenGL comparison renderer both start here, so that the two
differ only in the API they drive.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import geometry
from .scene import Camera, Scene, SceneObject
from .transforms import look_at, model_matrix, perspective


@dataclass(frozen=True, eq=False)
class PreparedObject:
    """One object to draw: its mesh key (shared meshes are uploaded once), model matrix
    (4, 4) float64, whether it is closed (back faces may be culled), and its material."""

    obj: SceneObject
    mesh_key: tuple
    model: np.ndarray
    closed: bool


@dataclass(frozen=True)
class FrameMatrices:
    """float64 (4, 4) matrices of one camera, Vulkan clip conventions (y down, depth
    reversed into [0, 1])."""

    view: np.ndarray
    proj: np.ndarray
    inv_view: np.ndarray
    inv_proj: np.ndarray


def mesh_key(scene: Scene, obj: SceneObject) -> tuple:
    if obj.shape == "mesh":
        path = Path(obj.mesh) if scene.base_dir is None else scene.base_dir / obj.mesh
        return ("mesh", str(path))
    return (obj.shape, obj.segments)


def load_mesh(key: tuple) -> geometry.Mesh:
    return geometry.load_mesh(key[1]) if key[0] == "mesh" else geometry.builtin(*key)


def prepare_objects(scene: Scene) -> list[PreparedObject]:
    return [
        PreparedObject(
            o,
            mesh_key(scene, o),
            model_matrix(o.position, o.rotation, o.scale),
            closed=o.shape != "mesh",
        )
        for o in scene.objects
    ]


def resolve_tonemap(scene: Scene, env_hdr: bool, float_output: bool) -> str:
    """``linear`` for float output; else the scene's, where ``auto`` is aces for HDR."""
    if float_output:
        return "linear"
    if scene.render.tonemap != "auto":
        return scene.render.tonemap
    return "aces" if env_hdr else "none"


def lod_notes(scene: Scene, levels: int) -> list[str]:
    """A note for each material whose blurred level lies past the cube's last level."""
    notes = []
    for i, o in enumerate(scene.objects):
        m = o.material
        if m.model != "mirror" and m.lod > levels - 1:
            notes.append(
                f"objects[{i}].material.lod = {m.lod:g} is past the cube's last "
                f"level {levels - 1}; the sampler clamps it there"
            )
    return notes


def frame_matrices(scene: Scene, camera: Camera | None = None) -> FrameMatrices:
    cam = camera or scene.camera
    r = scene.render
    view = look_at(cam.eye, cam.target, cam.up)
    proj = perspective(cam.fov_y, r.width / r.height, cam.near, cam.far)
    return FrameMatrices(view, proj, np.linalg.inv(view), np.linalg.inv(proj))
