"""What traced rays read of a glTF metallic-roughness surface besides its record
(`vkenv.trace`; shaders/glsl/trace.glsl): the GGX lobe's energy table, and the maps'
buffer of textured meshes — their triangles' texture coordinates and their textures'
texels."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .geometry import Mesh
from .pbr import TABLE_SIZE as ENERGY_SIZE
from .pbr import split_sum_table
from .scene import Scene
from .transforms import world_winding

# a record's "no such thing" in the maps' buffer (`surface_maps`)
NO_MAP = 0xFFFFFFFF


def metal_rough(scene: Scene) -> bool:
    """Some object of ``scene`` has the metal-rough BRDF (`MaterialModel.brdf`)."""
    return any(o.material.spec.brdf == "metal-rough" for o in scene.objects)


def energy_table(scene: Scene) -> np.ndarray:
    """(ENERGY_SIZE², 4) float32: the split-sum table of the GGX lobe
    (`vkenv.pbr.split_sum_table`, row by row: roughness down, sqrt(n.v) across; A, B, 0,
    0) that the metal-rough BRDF reads at every surface (its single scattering's energy,
    which sets the diffuse lobe's share and the multiple scattering's); none where no
    object's BRDF reads it."""
    if not metal_rough(scene):
        return np.zeros((0, 4), np.float32)
    return np.ascontiguousarray(split_sum_table(ENERGY_SIZE).reshape(-1, 4), np.float32)


# the textures traced rays read at a metal-rough surface, each with its vec4 and first
# component in the object's record (first texel row, width, height; trace.glsl decodes the
# base colour from sRGB); the normal and occlusion maps are not read by rays
TRACED_MAPS = (("base_colour", 10, 1), ("metallic_roughness", 11, 0))


def surface_maps(
    scene: Scene,
    meshes: Sequence[Mesh],
    analytic: Sequence[bool],
    models: Sequence[np.ndarray],
    objects: Any,
    records: np.ndarray,
) -> np.ndarray:
    """(M, 4) uint32: for each hittable metal-rough mesh that reads its glTF file's base
    colour or metallic-roughness texture, its triangles' texture coordinates (two vec4s a
    triangle, float bits: u0 v0 u1 v1, u2 v2 0 0, in the corners' traced order) and those
    textures' texels (rgba8, one uint each, four to a row), writing where each lies into
    ``records`` (vec4 10: the coordinates' first row, the base colour's first row, width,
    height; vec4 11: the metallic-roughness texture's)."""
    rows: list[np.ndarray] = []
    at = 0

    def put(block: np.ndarray) -> int:
        nonlocal at
        start = at
        rows.append(block)
        at += len(block)
        return start

    for i, o in enumerate(scene.objects):
        maps = textures_read(o, meshes[i])
        if not maps or analytic[i] or i not in objects.hittable:
            continue
        mesh = meshes[i]
        idx = world_winding(mesh.indices, np.asarray(models[i], np.float64)).astype(np.int64)
        uv = np.zeros((len(idx), 8), np.float32)
        uv[:, :6] = mesh.uv.astype(np.float32)[idx].reshape(-1, 6)
        head = records[i, 10].view(np.uint32)
        head[0] = put(uv.view(np.uint32).reshape(-1, 4))
        for slot, vec, comp in TRACED_MAPS:
            if slot not in maps:
                continue
            texels = np.ascontiguousarray(maps[slot].texels[..., :4], np.uint8)
            h, w = texels.shape[:2]
            packed = texels.reshape(-1, 4).view(np.uint32).ravel()
            packed = np.concatenate([packed, np.zeros(-len(packed) % 4, np.uint32)])
            rec = records[i, vec].view(np.uint32)
            rec[comp] = put(packed.reshape(-1, 4))
            rec[comp + 1 : comp + 3] = np.array([w, h], np.float32).view(np.uint32)
    return np.concatenate(rows) if rows else np.zeros((0, 4), np.uint32)


def textures_read(obj: Any, mesh: Mesh) -> dict:
    """The textures of `TRACED_MAPS` a metal-rough object reads from its glTF file, by
    slot (none where its material does not read its maps or the mesh has no uv)."""
    surface = mesh.surface
    m = obj.material
    if surface is None or m.spec.brdf != "metal-rough" or not m.maps:
        return {}
    if mesh.uv is None:
        return {}
    have = surface.maps()
    return {slot: have[slot] for slot, *_ in TRACED_MAPS if slot in have}


def trace_brdfs(scene: Scene, meshes: Sequence[Mesh]) -> int:
    """The traced shaders' TRACE_BRDFS constant for ``scene``: bit 0 where an object has
    the metal-rough BRDF, bit 1 where one reads textures (`textures_read`)."""
    textured = any(textures_read(o, m) for o, m in zip(scene.objects, meshes, strict=True))
    return int(metal_rough(scene)) | (2 if textured else 0)
