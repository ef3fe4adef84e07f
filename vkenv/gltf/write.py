"""A small glTF 2.0 writer (GLB): meshes of float32 attributes and uint32 indices, PNG
textures, nodes, cameras and materials given as the specification's JSON. It makes the
shipped asset (tools/make_assets.py) and the tests' files; it is not an exporter of
vkenv scenes."""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ATTRIBUTES = ("POSITION", "NORMAL", "TEXCOORD_0", "TANGENT")
TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}


@dataclass
class Primitive:
    """One triangle primitive: attribute arrays by glTF name, (T, 3) indices, material."""

    attributes: dict[str, np.ndarray]
    indices: np.ndarray
    material: int | None = None


@dataclass
class GlbWriter:
    """Collects meshes, images, materials, nodes and cameras, then `save` writes them."""

    meshes: list[list[Primitive]] = field(default_factory=list)
    images: list[np.ndarray] = field(default_factory=list)
    materials: list[dict[str, Any]] = field(default_factory=list)
    nodes: list[dict[str, Any]] = field(default_factory=list)
    cameras: list[dict[str, Any]] = field(default_factory=list)
    roots: list[int] = field(default_factory=list)

    def _blob(self, doc: Any, blob: bytearray, data: bytes, target: int | None) -> int:
        import pygltflib

        while len(blob) % 4:
            blob.append(0)
        doc.bufferViews.append(
            pygltflib.BufferView(
                buffer=0, byteOffset=len(blob), byteLength=len(data), target=target
            )
        )
        blob.extend(data)
        return len(doc.bufferViews) - 1

    def _accessor(self, doc: Any, blob: bytearray, array: np.ndarray, index: bool) -> int:
        import pygltflib

        a = np.ascontiguousarray(array, np.uint32 if index else np.float32)
        width = 1 if index else a.shape[1]
        target = pygltflib.ELEMENT_ARRAY_BUFFER if index else pygltflib.ARRAY_BUFFER
        view = self._blob(doc, blob, a.tobytes(), target)
        extra = {} if index else {"min": a.min(0).tolist(), "max": a.max(0).tolist()}
        doc.accessors.append(
            pygltflib.Accessor(
                bufferView=view,
                componentType=pygltflib.UNSIGNED_INT if index else pygltflib.FLOAT,
                count=a.size if index else len(a),
                type=TYPES[width],
                **(extra if a.shape[0] and not index else {}),
            )
        )
        return len(doc.accessors) - 1

    def document(self) -> Any:
        """The pygltflib document with its binary chunk set."""
        import pygltflib
        from PIL import Image

        doc = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator="vkenv"))
        blob = bytearray()
        for prims in self.meshes:
            out = []
            for p in prims:
                attrs = {k: self._accessor(doc, blob, v, False) for k, v in p.attributes.items()}
                out.append(
                    pygltflib.Primitive(
                        attributes=pygltflib.Attributes(**attrs),
                        indices=self._accessor(doc, blob, p.indices.reshape(-1), True),
                        material=p.material,
                    )
                )
            doc.meshes.append(pygltflib.Mesh(primitives=out))
        for i, texels in enumerate(self.images):
            png = io.BytesIO()
            Image.fromarray(np.asarray(texels, np.uint8)).save(png, "PNG")
            view = self._blob(doc, blob, png.getvalue(), None)
            doc.images.append(pygltflib.Image(bufferView=view, mimeType="image/png"))
            doc.textures.append(pygltflib.Texture(source=i, sampler=0))
        if self.images:
            doc.samplers.append(pygltflib.Sampler())
        doc.materials = [pygltflib.Material.from_dict(m) for m in self.materials]
        doc.nodes = [pygltflib.Node.from_dict(n) for n in self.nodes]
        doc.cameras = [pygltflib.Camera.from_dict(c) for c in self.cameras]
        doc.scenes = [pygltflib.Scene(nodes=self.roots or list(range(len(self.nodes))))]
        doc.scene = 0
        doc.buffers = [pygltflib.Buffer(byteLength=len(blob))]
        doc.set_binary_blob(bytes(blob))
        return doc

    def save(self, path: str | Path) -> Path:
        """Write the GLB to ``path`` (through a temporary file: never half-written)."""
        path = Path(path)
        tmp = path.with_name(path.name + ".part")
        self.document().save_binary(str(tmp))
        tmp.replace(path)
        return path
