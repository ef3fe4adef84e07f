"""The glTF container and its data: the document opened by pygltflib (GLB or JSON, its
version and required extensions checked), buffers (the GLB chunk, data URIs, files beside
it), accessors decoded with numpy as the specification says (strides, normalised
integers, sparse accessors) and images decoded by Pillow."""

from __future__ import annotations

import base64
import io
from pathlib import Path

import numpy as np

from ..errors import MeshError, not_a_file

COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16,
              5125: np.uint32, 5126: np.float32}  # fmt: skip
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
# Extensions whose data this reader cannot decode: a file that requires one is refused.
UNDECODABLE = ("KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_mesh_quantization")


def fail(path: Path, why: str) -> MeshError:
    return MeshError(f"{path}: {why}")


def open_document(path: Path):
    import pygltflib

    if kind := not_a_file(path, "glTF file"):
        raise fail(path, kind)
    try:
        doc = pygltflib.GLTF2().load(str(path))
    except Exception as exc:  # pygltflib raises many kinds for a bad file
        raise fail(path, f"cannot read glTF ({type(exc).__name__}: {exc})") from None
    if doc is None:
        raise fail(path, "cannot read glTF (not a glTF 2.0 JSON or GLB file)")
    version = str(getattr(doc.asset, "version", "") or "")
    if not version.startswith("2."):
        raise fail(path, f"asset.version is {version!r}; vkenv reads glTF 2.0")
    for ext in doc.extensionsRequired or []:
        if ext in UNDECODABLE:
            raise fail(path, f"requires {ext}, which vkenv cannot decode; export without it")
    return doc


class Reader:
    """The buffers and accessors of one open document."""

    def __init__(self, doc, path: Path):
        self.doc, self.path = doc, path
        self._buffers: dict[int, bytes] = {}

    def buffer(self, i: int) -> bytes:
        if i not in self._buffers:
            self._buffers[i] = self._load_uri(self.doc.buffers[i].uri, f"buffers[{i}]")
        return self._buffers[i]

    def _load_uri(self, uri: str | None, what: str) -> bytes:
        if uri is None:
            blob = self.doc.binary_blob()
            if blob is None:
                raise fail(self.path, f"{what} has no uri and the file no binary chunk")
            return bytes(blob)
        if uri.startswith("data:"):
            try:
                return base64.b64decode(uri.split(",", 1)[1])
            except (ValueError, IndexError):
                raise fail(self.path, f"{what}: a data URI that is not base64") from None
        from urllib.parse import unquote

        file = self.path.parent / unquote(uri)
        if kind := not_a_file(file, "file"):
            raise fail(self.path, f"{what}: {file.name}: {kind}")
        return file.read_bytes()

    def view(self, i: int) -> tuple[bytes, int, int | None]:
        """Buffer view ``i``: its bytes (up to its end only), where it starts, its stride."""
        bv = self.doc.bufferViews[i]
        data = self.buffer(bv.buffer)
        start = bv.byteOffset or 0
        if start + bv.byteLength > len(data):
            raise fail(self.path, f"bufferViews[{i}] reaches past its buffer")
        return memoryview(data)[: start + bv.byteLength], start, bv.byteStride

    def accessor(self, i: int) -> np.ndarray:
        """Accessor ``i`` as (count, width) float64 (normalised integers scaled to
        [0, 1] or [-1, 1]) or, for an index accessor, int64."""
        a = self.doc.accessors[i]
        dtype = np.dtype(COMPONENTS.get(a.componentType, np.void)).newbyteorder("<")
        if dtype.kind == "V" or a.type not in WIDTH:
            raise fail(self.path, f"accessors[{i}]: unknown type {a.type} {a.componentType}")
        width, count = WIDTH[a.type], a.count
        out = np.zeros((count, width), dtype)
        if a.bufferView is not None:
            data, start, stride = self.view(a.bufferView)
            start += a.byteOffset or 0
            item = dtype.itemsize * width
            stride = stride or item
            end = start + stride * (count - 1) + item if count else start
            if end > len(data):
                raise fail(self.path, f"accessors[{i}] reaches past its buffer view")
            raw = np.frombuffer(data, np.uint8, end - start, start)
            if count:
                rows = np.lib.stride_tricks.as_strided(raw, (count, item), (stride, 1))
                out = np.ascontiguousarray(rows).view(dtype).reshape(count, width)
        if a.sparse is not None:
            out = self._sparse(a, out.copy(), dtype, width, i)
        if a.componentType == 5126:
            values = out.astype(np.float64)
            if not np.isfinite(values).all():
                raise fail(self.path, f"accessors[{i}] holds NaN or Inf")
            return values
        if a.normalized:
            info = np.iinfo(dtype)
            return np.maximum(out.astype(np.float64) / info.max, -1.0)
        return out.astype(np.int64)

    def _sparse(self, a, out: np.ndarray, dtype, width: int, i: int) -> np.ndarray:
        s = a.sparse
        idt = np.dtype(COMPONENTS[s.indices.componentType]).newbyteorder("<")
        data, start, _ = self.view(s.indices.bufferView)
        idx = np.frombuffer(data, idt, s.count, start + (s.indices.byteOffset or 0))
        data, start, _ = self.view(s.values.bufferView)
        vals = np.frombuffer(data, dtype, s.count * width, start + (s.values.byteOffset or 0))
        if idx.size and int(idx.max()) >= len(out):
            raise fail(self.path, f"accessors[{i}]: a sparse index past the accessor")
        out[idx.astype(np.int64)] = vals.reshape(-1, width)
        return out

    def image(self, i: int) -> np.ndarray:
        from PIL import Image

        img = self.doc.images[i]
        if img.bufferView is not None:
            data, start, _ = self.view(img.bufferView)
            raw = data[start : start + self.doc.bufferViews[img.bufferView].byteLength]
        else:
            raw = self._load_uri(img.uri, f"images[{i}]")
        try:
            with Image.open(io.BytesIO(raw)) as im:
                return np.asarray(im.convert("RGBA"), np.uint8)
        except Exception as exc:
            raise fail(self.path, f"images[{i}]: cannot decode ({exc})") from None


def external_uris(path: Path) -> list[str]:
    """The file names (unescaped) a glTF file's buffers and images refer to, read from its
    JSON (the GLB's first chunk) without decoding anything; [] where it cannot be read
    (the reader then says why)."""
    import json
    import struct
    from urllib.parse import unquote

    try:
        with open(path, "rb") as f:
            head = f.read(12)
            if head[:4] == b"glTF":
                length, kind = struct.unpack("<II", f.read(8))
                text = f.read(length) if kind == 0x4E4F534A and length < 1 << 28 else b"{}"
            else:
                text = head + f.read(1 << 28)
        doc = json.loads(text)
        items = list(doc.get("buffers") or []) + list(doc.get("images") or [])
        uris = [i.get("uri") for i in items if isinstance(i, dict)]
    except (OSError, ValueError, AttributeError, struct.error):
        return []
    return [unquote(u) for u in uris if isinstance(u, str) and not u.startswith("data:")]
