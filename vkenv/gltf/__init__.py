"""glTF 2.0 files (.gltf, .glb) read with pygltflib: every triangle primitive of the
default scene a `Part` with its node's world transform baked in, its authored normals,
tangents and UVs, its metallic-roughness material and textures, and the file's cameras.

The accessors are decoded here with numpy (strides, normalised integers, sparse
accessors), as the specification says; pygltflib parses the JSON and the GLB container.
docs/gltf.md lists what is read, what is ignored (with a note) and what is refused.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import not_a_file
from .primitives import Part, merged, part_of
from .reader import Reader, checked_document, fail

if TYPE_CHECKING:
    from ..materials import Material

GLTF_SUFFIXES = (".gltf", ".glb")
MERGE_OVER = 256  # a file of more primitives has those of one material merged
MAX_PARTS = 1024  # parts drawn as objects, at most (each holds its own buffers)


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
    # an extension a material model reads (`vkenv.models.base.MaterialModel.gltf`): the
    # model, the fields it gave and its textures by slot
    model: str = "pbr"
    fields: Mapping[str, Any] = field(default_factory=dict)
    extra_maps: Mapping[str, Texture] = field(default_factory=dict)

    def maps(self) -> dict[str, Texture]:
        """The textures it has, by the name of the material slot."""
        slots = {
            "base_colour": self.base_colour_map,
            "metallic_roughness": self.metallic_roughness_map,
            "normal": self.normal_map,
            "occlusion": self.occlusion_map,
            **self.extra_maps,
        }
        return {k: t for k, t in slots.items() if t is not None}

    def bends_normals(self) -> bool:
        """It has a normal map (its own or its clear coat's): its surface needs tangents."""
        return any(k in self.maps() for k in NORMAL_MAPS)


# the material slots whose textures are normal maps (read in the surface's tangent frame)
NORMAL_MAPS = ("normal", "clearcoat_normal")
DEFAULT_MATERIAL = GltfMaterial("default")  # glTF's material of a primitive without one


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
    if doc.scenes:
        scene = doc.ref("scenes", 0 if doc.scene is None else doc.scene, "scene")
        roots = list(scene.nodes or [])
    else:
        roots = list(range(len(doc.nodes or [])))
    out, stack, seen = [], [(n, np.eye(4)) for n in reversed(roots)], set()
    while stack:
        n, parent = stack.pop()
        node = doc.ref("nodes", n, "a scene's node")
        if n in seen:
            continue  # a cycle: the file is invalid; each node is placed once
        seen.add(n)
        world = parent @ _node_matrix(node)
        out.append((n, world))
        stack.extend((c, world) for c in reversed(node.children or []))
    return out


def _texture(r: Reader, info, slot: str, notes: list[str], cache: dict) -> Texture | None:
    if info is None:
        return None
    tex = r.doc.ref("textures", info.index, f"{slot} texture")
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
    m = r.doc.ref("materials", i, f"materials[{i}]")
    name = m.name or f"materials[{i}]"
    notes: list[str] = []
    pbr = m.pbrMetallicRoughness
    if (m.emissiveFactor and any(m.emissiveFactor)) or m.emissiveTexture is not None:
        notes.append(f"{name}: emission ignored (vkenv lights by the environment only)")
    from ..models import GLTF_EXTENSIONS

    kw: dict[str, Any] = {}
    extensions = m.extensions or {}
    for ext in extensions:
        data = extensions.get(ext)
        model = GLTF_EXTENSIONS.get(ext)
        if model is None or "model" in kw:
            notes.append(f"{name}: {ext} ignored")
            continue
        read = lambda info, slot: _texture(r, info, slot, notes, cache)  # noqa: E731
        fields, maps = model.from_gltf(data, read)
        kw.update(model=model.name, fields=fields, extra_maps=maps)
    if (m.alphaMode or "OPAQUE") != "OPAQUE":
        notes.append(f"{name}: alphaMode {m.alphaMode} drawn opaque")
    if pbr is not None:
        kw |= {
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
    cam = doc.ref("cameras", c, f"{name}.camera")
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
def _read_cached(path: str, stamp: tuple, outside: bool) -> Asset:
    p = Path(path)
    doc = checked_document(p)
    from .. import budget

    need, words = doc.declared_bytes()
    budget.check(str(p), need, f"what the glTF file declares ({words})")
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
        mesh = doc.ref("meshes", node.mesh, f"{label}.mesh")
        for k, prim in enumerate(mesh.primitives):
            name = f"{label}/{mesh.name or f'meshes[{node.mesh}]'}" + (f"#{k}" if k else "")
            if (part := part_of(r, prim, world, name, notes)) is not None:
                parts.append(part)
    if not parts:
        raise fail(p, "the file's scene holds no triangles")
    if len(parts) > MERGE_OVER:
        joined = merged(parts)
        notes.append(
            f"{p.name}: {len(parts)} primitives, merged by material into {len(joined)} "
            f"parts (a file of more than {MERGE_OVER} primitives)"
        )
        parts = joined
    if len(parts) > MAX_PARTS:
        raise fail(p, f"{len(parts)} parts of distinct materials; vkenv draws at most {MAX_PARTS}")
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
    from .document import outside_allowed

    try:
        with np.errstate(all="ignore"):  # what overflows is refused as not finite
            where = p.resolve()  # one key for every spelling of the file's name
            return _read_cached(str(where), file_stamp(where), outside_allowed())
    except RecursionError:
        raise fail(p, "its structure is nested too deeply to be glTF") from None
    except (IndexError, KeyError, TypeError, AttributeError, ValueError, OverflowError) as exc:
        # a reference past its list, a field of the wrong type: the file breaks the schema
        raise fail(p, f"not a valid glTF file ({type(exc).__name__}: {exc})") from None


def named_files(path: Path) -> list[Path]:
    """The files a glTF file's buffers and images name (beside it, or where its URIs
    lead), read from its JSON once while it is unchanged."""
    st = path.stat()
    return [path.parent / u for u in _uris(str(path), st.st_mtime_ns, st.st_size)]


def file_stamp(path: Path) -> tuple:
    """What the file and the files its URIs name (buffers, images beside it) are now:
    (name, modification time, size) each, None for one missing. Its read is kept while
    this is the same."""
    st = path.stat()
    out = [(str(path), st.st_mtime_ns, st.st_size)]
    for q in named_files(path):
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
        if material.bends_normals() and part.uv is not None:
            tan = uv_tangents(p, n, uv, tri)
        else:
            tan = orthonormal_tangents(n, np.zeros_like(n))
    return p, n, uv, tan, tri


def material_of(m: GltfMaterial) -> Material:
    """The vkenv material of a glTF one: the ``pbr`` model with its factors, or the model
    of an extension it uses with the fields that gave (its textures are read from the
    file with the part's mesh)."""
    from ..materials import Material

    return Material(
        model=m.model,
        base_colour=tuple(min(1.0, max(0.0, c)) for c in m.base_colour[:3]),
        metallic=min(1.0, max(0.0, m.metallic)),
        roughness=min(1.0, max(0.0, m.roughness)),
        **m.fields,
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
