#!/usr/bin/env python3
"""Write the shipped glTF asset, assets/models/showcase.glb:

    python3 tools/make_gltf_asset.py

Five nodes in a small hierarchy, three materials with textures made here with numpy:
- a pedestal (a flattened cube, dielectric): grey tiles — a base colour texture, a normal
  map of bevelled tile edges (no TANGENT: the reader makes them from the UVs) and an
  occlusion map darkening the grooves;
- a gold ball (metal) whose metallic-roughness texture has bands of roughness 0.15 and 0.5;
- a turned, scaled group holding a copper torus knot (metal, roughness 0.3) and a red
  plastic ball (dielectric, roughness 0.35);
- two cameras, "front" and "above".
Every mesh has its normals authored (the built-in shapes' own); the file is what
`vkenv render assets/models/showcase.glb` and the README's glTF picture draw.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv import geometry  # noqa: E402
from vkenv.gltf.write import GlbWriter, Primitive  # noqa: E402

SIZE = 256  # texels a side of each texture
TILES = 4  # tiles a side of the pedestal's top


def sphere_uv(mesh: geometry.Mesh, segments: int, rings: int) -> np.ndarray:
    """geometry.sphere's grid: (rings + 1) rows pole to pole of (segments + 1) vertices."""
    k = np.arange(len(mesh.positions))
    cols = segments + 1
    return np.stack([(k % cols) / segments, (k // cols) / rings], 1)


def cube_uv(mesh: geometry.Mesh) -> np.ndarray:
    """Each face's four corners at the unit square's (the cube is 4 vertices a face)."""
    corners = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float64)
    return np.tile(corners, (len(mesh.positions) // 4, 1))


def tube_uv(mesh: geometry.Mesh, sides: int) -> np.ndarray:
    k = np.arange(len(mesh.positions))
    rings = len(mesh.positions) // sides
    return np.stack([(k // sides) / rings * 8.0, (k % sides) / sides], 1)


def tiles() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Base colour, normal map and occlusion of grey tiles with bevelled grooves."""
    c = (np.arange(SIZE) + 0.5) / SIZE * TILES
    u, v = np.meshgrid(c, c)
    fu, fv = u % 1.0, v % 1.0
    edge = np.minimum(np.minimum(fu, 1 - fu), np.minimum(fv, 1 - fv))
    height = np.clip(edge / 0.08, 0, 1)  # 0 in the groove, 1 on the tile
    checker = ((np.floor(u) + np.floor(v)) % 2).astype(np.float64)
    grey = 0.16 + 0.12 * checker
    colour = np.stack([grey, grey * 0.97, grey * 0.92], -1) * (0.55 + 0.45 * height[..., None])
    base = np.concatenate([np.round(255 * colour ** (1 / 2.2)), np.full((SIZE, SIZE, 1), 255)], -1)
    dh_du, dh_dv = np.gradient(height, axis=1), np.gradient(height, axis=0)
    k = 6.0
    # tangent space: +x along +u, +y up the image (against +v), +z out of the surface
    n = np.stack([-k * dh_du, k * dh_dv, np.ones_like(height)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    normal = np.concatenate([np.round((n + 1) * 127.5), np.full((SIZE, SIZE, 1), 255)], -1)
    ao = np.round(255 * (0.35 + 0.65 * height))
    occlusion = np.stack([ao, ao, ao, np.full_like(ao, 255)], -1)
    return (base.astype(np.uint8), np.clip(normal, 0, 255).astype(np.uint8),
            occlusion.astype(np.uint8))  # fmt: skip


def banded_roughness() -> np.ndarray:
    """Metallic-roughness: metal everywhere (blue 255), roughness bands 0.15 and 0.5."""
    v = (np.arange(SIZE) + 0.5) / SIZE
    rough = np.where((v * 6).astype(int) % 2 == 0, 0.15, 0.5)
    out = np.zeros((SIZE, SIZE, 4), np.uint8)
    out[..., 1] = np.round(255 * rough)[:, None]
    out[..., 2] = 255
    out[..., 3] = 255
    return out


def prim(mesh: geometry.Mesh, uv: np.ndarray, material: int, tangents: bool) -> Primitive:
    attrs = {"POSITION": mesh.positions, "NORMAL": mesh.normals, "TEXCOORD_0": uv}
    if tangents:
        t = np.cross([0.0, 1.0, 0.0], mesh.normals.astype(np.float64))
        t[np.linalg.norm(t, axis=1) < 1e-6] = [1.0, 0.0, 0.0]
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        attrs["TANGENT"] = np.concatenate([t, np.ones((len(t), 1))], 1)
    return Primitive(attrs, mesh.indices, material)


def quat(axis: tuple[float, float, float], degrees: float) -> list[float]:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(degrees) / 2
    return [*(a * math.sin(h)).tolist(), math.cos(h)]


def build() -> GlbWriter:
    w = GlbWriter()
    base, normal, occlusion = tiles()
    w.images += [base, normal, occlusion, banded_roughness()]
    w.materials += [
        {
            "name": "tiles",
            "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0,
                                     "roughnessFactor": 0.6},
            "normalTexture": {"index": 1, "scale": 1.0},
            "occlusionTexture": {"index": 2, "strength": 1.0},
        },
        {
            "name": "banded gold",
            "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.782, 0.344, 1.0],
                                     "metallicRoughnessTexture": {"index": 3}},
        },
        {
            "name": "copper",
            "pbrMetallicRoughness": {"baseColorFactor": [0.955, 0.638, 0.538, 1.0],
                                     "roughnessFactor": 0.3},
        },
        {
            "name": "red plastic",
            "pbrMetallicRoughness": {"baseColorFactor": [0.7, 0.05, 0.04, 1.0],
                                     "metallicFactor": 0.0, "roughnessFactor": 0.35},
        },
    ]  # fmt: skip
    ball = geometry.sphere(64, 32)
    cube = geometry.cube(1.0)
    knot = geometry.torus_knot(segments=192, sides=20)
    w.meshes += [
        [prim(cube, cube_uv(cube), 0, tangents=False)],
        [prim(ball, sphere_uv(ball, 64, 32), 1, tangents=True)],
        [prim(knot, tube_uv(knot, 20), 2, tangents=False)],
        [prim(ball, sphere_uv(ball, 64, 32), 3, tangents=True)],
    ]
    w.nodes = [
        {"name": "pedestal", "mesh": 0, "translation": [0, -0.6, 0], "scale": [3.2, 0.2, 2.2]},
        {"name": "gold ball", "mesh": 1, "translation": [-0.85, 0.0, 0.1], "scale": [0.5] * 3},
        {"name": "group", "translation": [0.75, 0.1, -0.1], "rotation": quat((0, 1, 0), -25),
         "scale": [0.8] * 3, "children": [3, 4]},
        {"name": "copper knot", "mesh": 2, "translation": [0.0, 0.05, 0.0],
         "rotation": quat((1, 0, 0), 70), "scale": [0.55] * 3},
        {"name": "red ball", "mesh": 3, "translation": [0.2, -0.55, 0.95], "scale": [0.25] * 3},
        {"name": "front", "camera": 0, "translation": [0.0, 0.9, 4.3],
         "rotation": quat((1, 0, 0), -12)},
        {"name": "above", "camera": 1, "translation": [0.0, 4.2, 1.2],
         "rotation": quat((1, 0, 0), -72)},
    ]  # fmt: skip
    w.cameras = [
        {"name": "front", "type": "perspective", "perspective": {"yfov": 0.62, "znear": 0.05,
                                                                 "aspectRatio": 4 / 3}},
        {"name": "above", "type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.05}},
    ]  # fmt: skip
    w.roots = [0, 1, 2, 5, 6]
    return w


def main() -> int:
    out = ROOT / "assets" / "models" / "showcase.glb"
    out.parent.mkdir(parents=True, exist_ok=True)
    build().save(out)
    print(f"wrote {out.relative_to(ROOT)} ({out.stat().st_size / 1024:.0f} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
