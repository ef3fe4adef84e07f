"""What traced rays read of a glTF metallic-roughness surface besides its record
(`vkenv.trace`; shaders/glsl/trace.glsl): the GGX lobe's energy table, and the maps'
buffer of textured meshes — their triangles' texture coordinates and their textures'
texels."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .geometry import Mesh
from .gltf import NORMAL_MAPS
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
# base colour from sRGB); a clear coat's strength (R), roughness (G) and normal map. The
# occlusion map is not read: it stands for the light that nearby geometry hides, which
# rays find for themselves (docs/scene-gltf.md).
TRACED_MAPS = (("base_colour", 10, 1), ("metallic_roughness", 11, 0), ("normal", 12, 0),
               ("clearcoat", 14, 0), ("clearcoat_roughness", 15, 0),
               ("clearcoat_normal", 16, 0))  # fmt: skip
# where the tangents' first row (vec4 11, w) and the normal map's scale (vec4 12, w) go
TANGENTS_AT, NORMAL_SCALE_AT = (11, 3), (12, 3)


def world_tangents(mesh: Mesh, model: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(T, 3, 4) float32: the tangents of the triangles ``idx`` (corners in their traced
    order) in world space, w the bitangent's sign — turned, as a tangent lies in the
    surface, by ``model``'s own 3x3 (a mirroring placement turns the sign, as the raster's
    reflect.vert does)."""
    m3 = np.asarray(model, np.float64)[:3, :3]
    tan = np.asarray(mesh.tangents, np.float64)
    out = np.empty((len(tan), 4), np.float64)
    out[:, :3] = tan[:, :3] @ m3.T
    out[:, 3] = tan[:, 3] * (-1.0 if np.linalg.det(m3) < 0.0 else 1.0)
    return out.astype(np.float32)[idx]


def surface_maps(
    scene: Scene,
    meshes: Sequence[Mesh],
    analytic: Sequence[bool],
    models: Sequence[np.ndarray],
    objects: Any,
    records: np.ndarray,
) -> np.ndarray:
    """(M, 4) uint32: for each hittable metal-rough mesh that reads its glTF file's base
    colour, metallic-roughness or normal texture, its triangles' texture coordinates (two
    vec4s a triangle, float bits: u0 v0 u1 v1, u2 v2 0 0, in the corners' traced order),
    with a normal map their corners' world tangents (three vec4s a triangle,
    `world_tangents`), and those textures' texels (rgba8, one uint each, four to a row),
    writing where each lies into ``records`` (vec4 10: the coordinates' first row, the base
    colour's first row, width, height; vec4 11: the metallic-roughness texture's, then the
    tangents' first row; vec4 12: the normal map's, then its scale)."""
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
        if any(k in maps for k in NORMAL_MAPS):
            tangents = world_tangents(mesh, models[i], idx)
            records[i, TANGENTS_AT[0]].view(np.uint32)[TANGENTS_AT[1]] = put(
                tangents.reshape(-1, 4).view(np.uint32)
            )
        if "normal" in maps:
            records[i, NORMAL_SCALE_AT[0], NORMAL_SCALE_AT[1]] = mesh.surface.normal_scale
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
    if mesh.tangents is None:  # a normal map needs its frame
        for k in NORMAL_MAPS:
            have.pop(k, None)
    return {slot: have[slot] for slot, *_ in TRACED_MAPS if slot in have}


def coated(obj: Any) -> bool:
    """A traced surface of ``obj`` may have a clear coat: its model's lobes have one (of
    any strength: a texture may hold it) over the metal-rough BRDF."""
    spec = obj.material.spec
    return spec.brdf == "metal-rough" and "coat" in spec.lobes


def trace_brdfs(scene: Scene, meshes: Sequence[Mesh]) -> int:
    """The traced shaders' TRACE_BRDFS constant for ``scene``: bit 0 where an object has
    the metal-rough BRDF, bit 1 where one reads textures (`textures_read`), bit 2 where one
    has a clear coat (`coated`)."""
    textured = any(textures_read(o, m) for o, m in zip(scene.objects, meshes, strict=True))
    coat = any(coated(o) for o in scene.objects)
    return int(metal_rough(scene)) | (2 if textured else 0) | (4 if coat else 0)
