"""The glTF document's data: its required extensions checked, buffers read as they are
needed (`vkenv.gltf.document` keeps them inside the model's folder and its budget),
accessors decoded with numpy as the specification says (strides, normalised integers,
sparse accessors) and images decoded by Pillow."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from .document import (
    COMPONENTS,
    WIDTH,
    Document,
    fail,
    integer,
    open_document,
    open_image,
)

# Extensions whose data this reader cannot decode: a file that requires one is refused
# with the reason; so is one that requires any other extension (none is read yet).
UNDECODABLE = ("KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_mesh_quantization")
READ_REQUIRED: frozenset[str] = frozenset()  # required extensions vkenv implements


def checked_document(path: Path) -> Document:
    """The document at ``path``, refused when it is not glTF 2.0 or requires an
    extension vkenv does not implement."""
    doc = open_document(path)
    asset = doc.asset
    version = str(asset.version or "") if asset is not None and hasattr(asset, "version") else ""
    if not version.startswith("2."):
        raise fail(path, f"asset.version is {version!r}; vkenv reads glTF 2.0")
    required = doc.extensionsRequired or []
    if not isinstance(required, list):
        raise fail(path, "extensionsRequired is not a list")
    for ext in required:
        if ext in UNDECODABLE:
            raise fail(path, f"requires {ext}, which vkenv cannot decode; export without it")
        if ext not in READ_REQUIRED:
            raise fail(path, f"extensionsRequired names {ext!r}, which vkenv does not implement")
    return doc


class Reader:
    """The buffers and accessors of one open document."""

    def __init__(self, doc: Document, path: Path):
        self.doc, self.path = doc, path
        self._buffers: dict[int, bytes] = {}
        self._accessors: dict[int, np.ndarray] = {}

    def buffer(self, i: int) -> bytes:
        if i not in self._buffers:
            self._buffers[i] = self.doc.read_buffer(i)
        return self._buffers[i]

    def view(self, i: int, where: str) -> tuple[memoryview, int, int, int | None]:
        """Buffer view ``i``: its buffer's bytes, where it starts, its length, its stride."""
        buf, start, length, stride = self.doc.view_range(i, where)
        return memoryview(self.buffer(buf)), start, length, stride

    def accessor(self, i: int, where: str = "accessor") -> np.ndarray:
        """Accessor ``i`` as (count, width) float64 (normalised integers scaled to
        [0, 1] or [-1, 1]) or, for an index accessor, int64; decoded once, read-only."""
        a = self.doc.ref("accessors", i, where)
        if i not in self._accessors:
            out = self._decode(a, i)
            out.flags.writeable = False  # shared by every primitive that names it
            self._accessors[i] = out
        return self._accessors[i]

    def _decode(self, a, i: int) -> np.ndarray:
        at = f"accessors[{i}]"
        if a.componentType not in COMPONENTS or a.type not in WIDTH:
            raise fail(self.path, f"{at}: unknown type {a.type!r} {a.componentType!r}")
        dtype = np.dtype(COMPONENTS[a.componentType]).newbyteorder("<")
        width = WIDTH[a.type]
        count = integer(a.count, f"{at}.count", self.path, 0, none=False)
        out = np.zeros((count, width), dtype)
        if a.bufferView is not None:
            data, start, length, stride = self.view(a.bufferView, f"{at}.bufferView")
            offset = integer(a.byteOffset, f"{at}.byteOffset", self.path) or 0
            item = dtype.itemsize * width
            stride = stride or item
            end = offset + stride * (count - 1) + item if count else offset
            if end > length:
                raise fail(self.path, f"{at} reaches past its buffer view")
            if count:
                raw = np.frombuffer(data, np.uint8, end - offset, start + offset)
                rows = np.lib.stride_tricks.as_strided(raw, (count, item), (stride, 1))
                out = np.ascontiguousarray(rows).view(dtype).reshape(count, width)
        if a.sparse is not None:
            out = self._sparse(a, out.copy(), dtype, width, at)
        if a.componentType == 5126:
            values = out.astype(np.float64)
            if not np.isfinite(values).all():
                raise fail(self.path, f"{at} holds NaN or Inf")
            return values
        if a.normalized:
            info = np.iinfo(dtype)
            return np.maximum(out.astype(np.float64) / info.max, -1.0)
        return out.astype(np.int64)

    def _sparse(self, a, out: np.ndarray, dtype, width: int, at: str) -> np.ndarray:
        s = a.sparse
        n = integer(s.count, f"{at}.sparse.count", self.path, 1, none=False)
        if n > len(out):
            raise fail(self.path, f"{at}.sparse.count {n} is over the accessor's {len(out)}")
        ind, val = s.indices, s.values
        if ind is None or val is None or ind.componentType not in (5121, 5123, 5125):
            raise fail(self.path, f"{at}.sparse: indices and values are required")
        idt = np.dtype(COMPONENTS[ind.componentType]).newbyteorder("<")
        parts = []
        for what, ref, dt, w in (("indices", ind, idt, 1), ("values", val, dtype, width)):
            data, start, length, _ = self.view(ref.bufferView, f"{at}.sparse.{what}")
            off = integer(ref.byteOffset, f"{at}.sparse.{what}.byteOffset", self.path) or 0
            if off + n * w * dt.itemsize > length:
                raise fail(self.path, f"{at}.sparse.{what} reaches past its buffer view")
            parts.append(np.frombuffer(data, dt, n * w, start + off))
        idx, vals = parts
        if int(idx.max()) >= len(out):
            raise fail(self.path, f"{at}: a sparse index past the accessor")
        out[idx.astype(np.int64)] = vals.reshape(-1, width)
        return out

    def image(self, i: int) -> np.ndarray:

        img = self.doc.ref("images", i, f"images[{i}]")
        if img.bufferView is not None:
            data, start, length, _ = self.view(img.bufferView, f"images[{i}].bufferView")
            raw = bytes(data[start : start + length])
        else:
            raw = self.doc.uri_bytes(img.uri, f"images[{i}]")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the budget counted it (`declared_bytes`)
                with open_image(raw) as im:
                    return np.asarray(im.convert("RGBA"), np.uint8)
        except Exception as exc:
            raise fail(self.path, f"images[{i}]: cannot decode ({exc})") from None


def external_uris(path: Path) -> list[str]:
    """The file names (unescaped) a glTF file's buffers and images refer to, read from its
    JSON (the GLB's first chunk) without decoding anything; [] where it cannot be read
    (the reader then says why)."""
    from urllib.parse import unquote

    from ..errors import VkenvError

    try:
        doc = open_document(path)
        items = list(doc.buffers or []) + list(doc.images or [])
        uris = [getattr(i, "uri", None) for i in items]
    except (VkenvError, OSError, TypeError):
        return []
    return [unquote(u) for u in uris if isinstance(u, str) and not u.startswith("data:")]


__all__ = ["Reader", "checked_document", "external_uris", "fail"]
