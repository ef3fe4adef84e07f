"""glTF 2.0 files (.gltf, .glb) read with pygltflib: every triangle primitive of the
default scene a `Part` with its node's world transform baked in, its authored normals,
tangents and UVs, its metallic-roughness material and textures, and the file's cameras.

The accessors are decoded here with numpy (strides, normalised integers, sparse
accessors), as the specification says; pygltflib parses the JSON and the GLB container.
docs/gltf.md lists what is read, what is ignored (with a note) and what is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import not_a_file
from .reader import Reader, fail, open_document

if TYPE_CHECKING:
    from ..materials import Material

GLTF_SUFFIXES = (".gltf", ".glb")
TRIANGLES, STRIP, FAN = 4, 5, 6


def is_gltf(path: str | Path) -> bool:
    return Path(path).suffix.lower() in GLTF_SUFFIXES


@dataclass(frozen=True, eq=False)
class Texture:
    """One texture a material reads: (H, W, 4) uint8 texels, the UV set it reads."""

    texels: np.ndarray = field(repr=False)
    name: str = "texture"
    uv_set: int = 0


@dataclass(frozen=True, eq=False)
class GltfMaterial:
    """A glTF metallic-roughness material: factors and (optional) textures. The base
    colour texture is sRGB-encoded, the others linear (glTF 2.0 §3.9)."""

    name: str
    base_colour: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    metallic: float = 1.0
    roughness: float = 1.0
    base_colour_map: Texture | None = None
    metallic_roughness_map: Texture | None = None  # B metallic, G roughness
    normal_map: Texture | None = None
    normal_scale: float = 1.0
    occlusion_map: Texture | None = None  # R
    occlusion_strength: float = 1.0
    notes: tuple[str, ...] = ()

    def maps(self) -> dict[str, Texture]:
        """The textures it has, by the name of the material slot."""
        slots = {
            "base_colour": self.base_colour_map,
            "metallic_roughness": self.metallic_roughness_map,
            "normal": self.normal_map,
            "occlusion": self.occlusion_map,
        }
        return {k: t for k, t in slots.items() if t is not None}


DEFAULT_MATERIAL = GltfMaterial("default")  # glTF's material of a primitive without one


@dataclass(frozen=True, eq=False)
class Part:
    """One triangle primitive in world space (its nodes' transforms applied): positions
    (V, 3), normals (V, 3) unit or None where the file has none, uv (V, 2) or None,
    tangents (V, 4) (xyz unit, w the bitangent's sign) or None, indices (T, 3)
    counter-clockwise seen from the front."""

    name: str
    positions: np.ndarray
    normals: np.ndarray | None
    uv: np.ndarray | None
    tangents: np.ndarray | None
    indices: np.ndarray
    material: int | None


@dataclass(frozen=True)
class GltfCamera:
    """A perspective camera of the file, placed by its node."""

    name: str
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    fov_y: float  # degrees
    near: float
    far: float  # inf where the file gives none


@dataclass(frozen=True, eq=False)
class Asset:
    path: Path
    parts: tuple[Part, ...]
    materials: tuple[GltfMaterial, ...]
    cameras: tuple[GltfCamera, ...]
    notes: tuple[str, ...] = field(default=())

    def material(self, part: Part) -> GltfMaterial:
        return DEFAULT_MATERIAL if part.material is None else self.materials[part.material]


def _node_matrix(node) -> np.ndarray:
    if node.matrix is not None:
        return np.asarray(node.matrix, np.float64).reshape(4, 4).T  # column-major
    t = np.asarray(node.translation or (0, 0, 0), np.float64)
    x, y, z, w = np.asarray(node.rotation or (0, 0, 0, 1), np.float64)
    s = np.asarray(node.scale or (1, 1, 1), np.float64)
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r * s[None, :]
    m[:3, 3] = t
    return m


def _walk(doc) -> list[tuple[int, np.ndarray]]:
    """(node, world matrix) of every node of the default scene (or the first)."""
    roots = (doc.scenes[doc.scene or 0].nodes or []) if doc.scenes else range(len(doc.nodes))
    out, stack, seen = [], [(int(n), np.eye(4)) for n in reversed(roots)], set()
    while stack:
        n, parent = stack.pop()
        if n in seen:
            continue  # a cycle: the file is invalid; each node is placed once
        seen.add(n)
        world = parent @ _node_matrix(doc.nodes[n])
        out.append((n, world))
        stack.extend((int(c), world) for c in reversed(doc.nodes[n].children or []))
    return out


def _triangles(mode: int, idx: np.ndarray) -> np.ndarray:
    if mode == STRIP:
        k = np.arange(len(idx) - 2)
        tri = np.stack([idx[k], idx[k + 1 + k % 2], idx[k + 2 - k % 2]], 1)
    elif mode == FAN:
        k = np.arange(1, len(idx) - 1)
        tri = np.stack([np.full(len(k), idx[0]), idx[k], idx[k + 1]], 1)
    else:
        tri = idx[: len(idx) // 3 * 3].reshape(-1, 3)
    return tri


def _part(r: Reader, prim, world: np.ndarray, name: str, notes: list[str]) -> Part | None:
    attrs = prim.attributes
    mode = TRIANGLES if prim.mode is None else prim.mode
    if mode not in (TRIANGLES, STRIP, FAN):
        notes.append(f"{name}: points or lines (mode {mode}) skipped")
        return None
    if attrs.POSITION is None:
        return None
    p = r.accessor(attrs.POSITION)[:, :3]
    idx = np.arange(len(p)) if prim.indices is None else r.accessor(prim.indices).reshape(-1)
    if idx.size and (idx.min() < 0 or idx.max() >= len(p)):
        raise fail(r.path, f"{name}: an index past its {len(p)} vertices")
    tri = _triangles(mode, idx)
    m3 = world[:3, :3]
    if not abs(np.linalg.det(m3)) > 1e-30:
        notes.append(f"{name}: its node's transform collapses it (scale 0): skipped")
        return None
    positions = p @ m3.T + world[:3, 3]
    normals = tangents = uv = None
    if attrs.NORMAL is not None:
        n = r.accessor(attrs.NORMAL)[:, :3] @ np.linalg.inv(m3)  # the inverse transpose
        normals = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    if attrs.TEXCOORD_0 is not None:
        uv = r.accessor(attrs.TEXCOORD_0)[:, :2]
    flip = np.linalg.det(m3) < 0  # a mirroring transform turns the front face (§3.7.4)
    if attrs.TANGENT is not None:
        t = r.accessor(attrs.TANGENT)
        xyz = t[:, :3] @ m3.T
        xyz /= np.maximum(np.linalg.norm(xyz, axis=1, keepdims=True), 1e-300)
        sign = np.where(t[:, 3] < 0, -1.0, 1.0) * (-1.0 if flip else 1.0)
        tangents = np.concatenate([xyz, sign[:, None]], 1)
    if flip:
        tri = tri[:, ::-1]
    return Part(name, positions, normals, uv, tangents, np.ascontiguousarray(tri), prim.material)


def _texture(r: Reader, info, slot: str, notes: list[str], cache: dict) -> Texture | None:
    if info is None:
        return None
    tex = r.doc.textures[info.index]
    if tex.source is None:
        notes.append(f"textures[{info.index}] ({slot}) has no image: ignored")
        return None
    if (info.extensions or {}).get("KHR_texture_transform"):
        notes.append(f"{slot}: KHR_texture_transform ignored")
    if tex.source not in cache:
        cache[tex.source] = r.image(tex.source)
    uv_set = info.texCoord or 0
    if uv_set != 0:
        notes.append(f"{slot} reads TEXCOORD_{uv_set}; vkenv reads TEXCOORD_0 for it")
    return Texture(cache[tex.source], f"images[{tex.source}]", 0)


def _material(r: Reader, i: int, cache: dict) -> GltfMaterial:
    m = r.doc.materials[i]
    name = m.name or f"materials[{i}]"
    notes: list[str] = []
    pbr = m.pbrMetallicRoughness
    if (m.emissiveFactor and any(m.emissiveFactor)) or m.emissiveTexture is not None:
        notes.append(f"{name}: emission ignored (vkenv lights by the environment only)")
    for ext in m.extensions or {}:
        notes.append(f"{name}: {ext} ignored")
    if (m.alphaMode or "OPAQUE") != "OPAQUE":
        notes.append(f"{name}: alphaMode {m.alphaMode} drawn opaque")
    kw = {}
    if pbr is not None:
        kw = {
            "base_colour": tuple(float(c) for c in (pbr.baseColorFactor or (1, 1, 1, 1))),
            "metallic": float(1.0 if pbr.metallicFactor is None else pbr.metallicFactor),
            "roughness": float(1.0 if pbr.roughnessFactor is None else pbr.roughnessFactor),
            "base_colour_map": _texture(r, pbr.baseColorTexture, "baseColor", notes, cache),
            "metallic_roughness_map": _texture(
                r, pbr.metallicRoughnessTexture, "metallicRoughness", notes, cache
            ),
        }
    if m.normalTexture is not None:
        kw["normal_map"] = _texture(r, m.normalTexture, "normal", notes, cache)
        kw["normal_scale"] = float(1.0 if m.normalTexture.scale is None else m.normalTexture.scale)
    if m.occlusionTexture is not None:
        kw["occlusion_map"] = _texture(r, m.occlusionTexture, "occlusion", notes, cache)
        s = m.occlusionTexture.strength
        kw["occlusion_strength"] = float(1.0 if s is None else s)
    return GltfMaterial(name, notes=tuple(notes), **kw)


def _camera(doc, c: int, world: np.ndarray, name: str) -> GltfCamera | None:
    cam = doc.cameras[c]
    if cam.type != "perspective" or cam.perspective is None:
        return None
    m3 = world[:3, :3]
    eye = world[:3, 3]
    fwd = m3 @ np.array([0.0, 0.0, -1.0])  # a camera looks down its -Z, +Y up (§3.10)
    up = m3 @ np.array([0.0, 1.0, 0.0])
    fwd /= np.linalg.norm(fwd)
    ps = cam.perspective
    far = math.inf if ps.zfar is None else float(ps.zfar)
    return GltfCamera(
        cam.name or name,
        tuple(map(float, eye)),
        tuple(map(float, eye + fwd)),
        tuple(map(float, up / np.linalg.norm(up))),
        math.degrees(float(ps.yfov)),
        float(ps.znear),
        far,
    )


@lru_cache(maxsize=8)
def _read_cached(path: str, stamp: tuple) -> Asset:
    p = Path(path)
    doc = open_document(p)
    r = Reader(doc, p)
    notes: list[str] = []
    parts, cameras = [], []
    for n, world in _walk(doc):
        node = doc.nodes[n]
        label = node.name or f"nodes[{n}]"
        if node.camera is not None and (c := _camera(doc, node.camera, world, label)):
            cameras.append(c)
        if node.mesh is None:
            continue
        mesh = doc.meshes[node.mesh]
        for k, prim in enumerate(mesh.primitives):
            name = f"{label}/{mesh.name or f'meshes[{node.mesh}]'}" + (f"#{k}" if k else "")
            if (part := _part(r, prim, world, name, notes)) is not None:
                parts.append(part)
    if not parts:
        raise fail(p, "the file's scene holds no triangles")
    if doc.animations or doc.skins:
        notes.append(f"{p.name}: animations and skins ignored (the rest pose is drawn)")
    cache: dict = {}
    materials = tuple(_material(r, i, cache) for i in range(len(doc.materials or [])))
    for part in parts:
        if part.material is not None and not 0 <= part.material < len(materials):
            raise fail(p, f"{part.name}: material {part.material} of {len(materials)}")
    for m in materials:
        notes.extend(m.notes)
    return Asset(p, tuple(parts), materials, tuple(cameras), tuple(dict.fromkeys(notes)))


def read_gltf(path: str | Path) -> Asset:
    """The file at ``path`` read (kept while it is unchanged: a scene's parts read it once)."""
    p = Path(path)
    if kind := not_a_file(p, "glTF file"):
        raise fail(p, kind)
    from .. import budget

    size = p.stat().st_size
    budget.check(str(p), budget.mesh_file_bytes(p), f"a {size / 2**20:.1f} MiB glTF file")
    try:
        return _read_cached(str(p.resolve()), file_stamp(p))
    except (IndexError, KeyError, TypeError, AttributeError, ValueError) as exc:
        # a reference past its list, a field of the wrong type: the file breaks the schema
        raise fail(p, f"not a valid glTF file ({type(exc).__name__}: {exc})") from None


def file_stamp(path: Path) -> tuple:
    """What the file and the files its URIs name (buffers, images beside it) are now:
    (name, modification time, size) each, None for one missing. Its read is kept while
    this is the same."""
    st = path.stat()
    out = [(str(path), st.st_mtime_ns, st.st_size)]
    # the names are the file's own: read from it once while it is unchanged
    for q in (path.parent / u for u in _uris(str(path), st.st_mtime_ns, st.st_size)):
        try:
            sq = q.stat()
            out.append((str(q), sq.st_mtime_ns, sq.st_size))
        except OSError:
            out.append((str(q), None))
    return tuple(out)


@lru_cache(maxsize=32)
def _uris(path: str, mtime: int, size: int) -> tuple[str, ...]:
    from .reader import external_uris

    return tuple(external_uris(Path(path)))


def part_arrays(part: Part, material: GltfMaterial) -> tuple[np.ndarray, ...]:
    """Positions, normals, uv, tangents and indices of ``part`` with normals made where
    the file has none (crease normals: flat across sharp edges, glTF's flat normals on a
    faceted model) and tangents where a normal map needs them and the file has none."""
    from ..normals import crease_normals, orthonormal_tangents, uv_tangents

    p, n, uv, tan, tri = part.positions, part.normals, part.uv, part.tangents, part.indices
    if n is None:
        p2, n, tri2 = crease_normals(p, tri)
        source = np.empty(len(p2), np.int64)
        source[tri2.reshape(-1)] = tri.reshape(-1)  # each new vertex's old one
        uv = None if uv is None else uv[source]
        tan = None if tan is None else tan[source]
        p, tri = p2, tri2
    if uv is None:
        uv = np.zeros((len(p), 2))
    if tan is None:
        if material.normal_map is not None and part.uv is not None:
            tan = uv_tangents(p, n, uv, tri)
        else:
            tan = orthonormal_tangents(n, np.zeros_like(n))
    return p, n, uv, tan, tri


def material_of(m: GltfMaterial) -> Material:
    """The vkenv material of a glTF one: the ``pbr`` model with its factors (its textures
    are read from the file with the part's mesh)."""
    from ..materials import Material

    return Material(
        model="pbr",
        base_colour=tuple(min(1.0, max(0.0, c)) for c in m.base_colour[:3]),
        metallic=min(1.0, max(0.0, m.metallic)),
        roughness=min(1.0, max(0.0, m.roughness)),
    )


def camera_named(asset: Asset, name: str | None) -> GltfCamera | None:
    """The file's camera called ``name`` (None: its first, or None where it has none)."""
    if name is None:
        return asset.cameras[0] if asset.cameras else None
    for c in asset.cameras:
        if c.name == name:
            return c
    names = ", ".join(repr(c.name) for c in asset.cameras) or "none"
    raise fail(asset.path, f"no camera named {name!r}; the file's cameras: {names}")
