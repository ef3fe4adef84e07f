"""The glTF container opened without trusting it: the GLB header and chunks checked against
the file (version 2, lengths inside it), the JSON parsed by the standard library (nesting
and size bounded), every URI resolved inside the model's own folder (unless the user opts
out), and what the document declares (buffers, accessors, images) counted against the
memory budget before any of it is read.

The JSON's objects read as attributes (``doc.accessors[0].count``; None where a key is
absent), the names the specification gives them.
"""

from __future__ import annotations

import base64
import io
import json
import os
import re
import struct
import warnings
from pathlib import Path
from typing import Any
from urllib.parse import unquote

import numpy as np

from ..errors import MeshError, not_a_file

OUTSIDE_ENV = "VKENV_GLTF_OUTSIDE"  # 1: a model may read files outside its folder
GLB_MAGIC, GLB_JSON, GLB_BIN = b"glTF", 0x4E4F534A, 0x004E4942
MAX_JSON = 256 * 2**20  # a JSON document larger than this is no model people make
JSON_BYTES = 12  # Python objects of a parsed JSON document, a byte of its text (measured 7-10)
COMPONENT_BYTES = 48  # an accessor's component decoded, placed, meshed and uploaded
PIXEL_BYTES = 24  # an image decoded, made RGBA, its mips and the upload (measured 19.4)
PEEK = 2**20  # bytes of an image read to learn its size
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16,
              5125: np.uint32, 5126: np.float32}  # fmt: skip


def fail(path: Path, why: str) -> MeshError:
    return MeshError(f"{path}: {why}")


def outside_allowed() -> bool:
    """Whether a model may name files outside its folder (``--allow-outside-files``)."""
    return os.environ.get(OUTSIDE_ENV) == "1"


class Json:
    """A JSON object whose members read as attributes, None where absent."""

    __slots__ = ("_d",)

    def __init__(self, d: dict) -> None:
        self._d = d

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        return self._d.get(name)

    def __iter__(self):
        return iter(self._d)

    def __len__(self) -> int:
        return len(self._d)

    def __contains__(self, key: object) -> bool:
        return key in self._d

    def get(self, key: str, default: Any = None) -> Any:
        return self._d.get(key, default)

    def __repr__(self) -> str:
        return f"Json({self._d!r})"


def integer(value: Any, where: str, path: Path, low: int = 0, none: bool = True) -> int | None:
    """``value`` as a JSON integer of at least ``low`` (None allowed where ``none``)."""
    if value is None and none:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise fail(path, f"{where} is {value!r}; it must be a whole number >= {low}")
    return value


class Document:
    """One glTF file's JSON (its members as attributes: ``doc.nodes``) and where its GLB
    binary chunk lies; buffers and images read on demand, from inside its folder."""

    def __init__(self, path: Path, root: Json, bin_chunk: tuple[int, int] | None) -> None:
        self.path, self.root, self.bin_chunk = path, root, bin_chunk
        self.folder = path.parent.resolve()
        self._buffer_sizes: dict[int, int] = {}
        self._image_sizes: dict[int, tuple[int, int]] = {}

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.root, name)

    def ref(self, kind: str, i: Any, where: str) -> Json:
        """``kind``[``i``] (``where`` names the reference), or a one-line error."""
        items = self.root.get(kind) or []
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(items):
            raise fail(self.path, f"{where} names {kind}[{i!r}]; the file has {len(items)}")
        item = items[i]
        if not isinstance(item, Json):
            raise fail(self.path, f"{kind}[{i}] is not a JSON object")
        return item

    # -- files named by URIs ----------------------------------------------------------------
    def local_file(self, uri: str, where: str) -> Path:
        """The file a relative URI names, inside the model's folder (its %-escapes undone);
        anything else is refused in one line unless `outside_allowed`."""
        if SCHEME.match(uri):
            scheme = uri.split(":", 1)[0]
            raise fail(self.path, f"{where}: {uri!r}: a {scheme}: URI is not read (only files)")
        name = unquote(uri)
        file = (self.folder / name).resolve()
        if not outside_allowed() and not file.is_relative_to(self.folder):
            raise fail(
                self.path,
                f"{where}: {uri!r} is outside the model's folder {self.folder}; a model reads "
                "only its own folder's files (--allow-outside-files, or "
                f"{OUTSIDE_ENV}=1, to read it anyway)",
            )
        if kind := not_a_file(file, "file"):
            raise fail(self.path, f"{where}: {name}: {kind}")
        return file

    def uri_bytes(self, uri: Any, where: str, limit: int | None = None) -> bytes:
        """What ``uri`` holds (a data URI's bytes or a file's), at most ``limit`` bytes."""
        if not isinstance(uri, str):
            raise fail(self.path, f"{where}.uri is {uri!r}, not a string")
        if uri.startswith("data:"):
            try:
                data = base64.b64decode(uri.split(",", 1)[1], validate=False)
            except (ValueError, IndexError):
                raise fail(self.path, f"{where}: a data URI that is not base64") from None
            return data if limit is None else data[:limit]
        file = self.local_file(uri, where)
        with open(file, "rb") as f:
            return f.read(-1 if limit is None else limit)

    def buffer_size(self, i: int) -> int:
        """Buffer ``i``'s declared byteLength, checked against what holds it."""
        if i not in self._buffer_sizes:
            self._buffer_sizes[i] = self._buffer_size(i)
        return self._buffer_sizes[i]

    def _buffer_size(self, i: int) -> int:
        b = self.ref("buffers", i, f"buffers[{i}]")
        n = integer(b.byteLength, f"buffers[{i}].byteLength", self.path, 0, none=False)
        if b.uri is None:
            if i != 0 or self.bin_chunk is None:
                raise fail(self.path, f"buffers[{i}] has no uri and the file no binary chunk")
            have, what = self.bin_chunk[1], "the GLB's binary chunk"
        elif isinstance(b.uri, str) and b.uri.startswith("data:"):
            have, what = len(b.uri) * 3 // 4, "its data URI"
        else:
            file = self.local_file(b.uri, f"buffers[{i}]") if isinstance(b.uri, str) else None
            if file is None:
                raise fail(self.path, f"buffers[{i}].uri is {b.uri!r}, not a string")
            have, what = file.stat().st_size, file.name
        if n > have:
            raise fail(self.path, f"buffers[{i}] declares {n} bytes; {what} holds {have}")
        return n

    def read_buffer(self, i: int) -> bytes:
        """Buffer ``i``: its declared bytes, and no more."""
        n = self.buffer_size(i)
        b = self.root.buffers[i]
        if b.uri is None:
            with open(self.path, "rb") as f:
                f.seek(self.bin_chunk[0])
                data = f.read(n)
        else:
            data = self.uri_bytes(b.uri, f"buffers[{i}]", n)
        if len(data) < n:
            raise fail(self.path, f"buffers[{i}] declares {n} bytes; {len(data)} could be read")
        return data

    def view_range(self, i: Any, where: str) -> tuple[int, int, int, int | None]:
        """Buffer view ``i``: (buffer, first byte, byte length, stride), inside its buffer."""
        bv = self.ref("bufferViews", i, where)
        at = f"bufferViews[{i}]"
        buf = integer(bv.buffer, f"{at}.buffer", self.path, none=False)
        start = integer(bv.byteOffset, f"{at}.byteOffset", self.path) or 0
        length = integer(bv.byteLength, f"{at}.byteLength", self.path, 1, none=False)
        stride = integer(bv.byteStride, f"{at}.byteStride", self.path, 4)
        if stride is not None and stride > 252:
            raise fail(self.path, f"{at}.byteStride is {stride}; at most 252")
        if start + length > self.buffer_size(buf):
            raise fail(self.path, f"{at} reaches past its buffer")
        return buf, start, length, stride

    def peek_image(self, i: int) -> bytes:
        """The first bytes of image ``i`` (enough for its header), read without reading
        the buffer that holds it."""
        img = self.ref("images", i, f"images[{i}]")
        if img.bufferView is None:
            return self.uri_bytes(img.uri, f"images[{i}]", PEEK)
        buf, start, length, _ = self.view_range(img.bufferView, f"images[{i}].bufferView")
        b = self.root.buffers[buf]
        n = min(length, PEEK)
        if b.uri is None:
            with open(self.path, "rb") as f:
                f.seek(self.bin_chunk[0] + start)
                return f.read(n)
        if b.uri.startswith("data:"):
            return self.uri_bytes(b.uri, f"buffers[{buf}]")[start : start + n]
        with open(self.local_file(b.uri, f"buffers[{buf}]"), "rb") as f:
            f.seek(start)
            return f.read(n)

    # -- what it declares -------------------------------------------------------------------
    def declared_bytes(self) -> tuple[int, str]:
        """Memory reading the document takes at most, from what it declares (every
        buffer's length, every accessor's count, every image's size from its header),
        before any of it is read; and what was counted, in words."""
        buffers = sum(self.buffer_size(i) for i in range(len(self.root.buffers or [])))
        components = 0
        for i, a in enumerate(self.root.accessors or []):
            if not isinstance(a, Json):
                raise fail(self.path, f"accessors[{i}] is not a JSON object")
            count = integer(a.count, f"accessors[{i}].count", self.path, 0, none=False)
            if a.type not in WIDTH or a.componentType not in COMPONENTS:
                raise fail(
                    self.path, f"accessors[{i}]: unknown type {a.type!r} {a.componentType!r}"
                )
            components += count * WIDTH[a.type]
        sizes = [self.image_size(i) for i in range(len(self.root.images or []))]
        pixels = sum(w * h for w, h in sizes)
        need = buffers + components * COMPONENT_BYTES + pixels * PIXEL_BYTES
        words = (
            f"{buffers / 2**20:.1f} MiB of buffers, {components:,} accessor values and "
            f"{pixels / 1e6:.1f} Mpixel of images"
        )
        return need, words

    def image_size(self, i: int) -> tuple[int, int]:
        """(width, height) of image ``i``, from its header."""
        if i not in self._image_sizes:
            head = self.peek_image(i)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # the budget, not Pillow, bounds it
                    self._image_sizes[i] = header_size(head)
            except Exception as exc:  # Pillow raises many kinds for a bad header
                raise fail(self.path, f"images[{i}]: cannot decode ({exc})") from None
        return self._image_sizes[i]


def header_size(head: bytes) -> tuple[int, int]:
    """(width, height) an image's first bytes declare, without decoding a pixel."""
    with open_image(head) as im:
        return im.size


def open_image(data: bytes) -> Any:
    """An image opened by the Pillow plugin that knows its format, without Pillow's
    decompression-bomb check (which refused a 16384² texture whatever the memory): the
    memory budget counted it from its header before (`Document.declared_bytes`)."""
    from PIL import Image

    Image.init()
    for name in Image.ID:
        factory, accept = Image.OPEN[name]
        if accept is None or accept(data[:16]):
            try:
                return factory(io.BytesIO(data), "")
            except (SyntaxError, OSError, ValueError, IndexError, struct.error):
                continue
    raise ValueError("not an image format Pillow reads")


def open_document(path: Path) -> Document:
    """The document of the .gltf or .glb file at ``path``: its container checked and its
    JSON parsed (nothing else read)."""
    if kind := not_a_file(path, "glTF file"):
        raise fail(path, kind)
    size = path.stat().st_size
    with open(path, "rb") as f:
        head = f.read(12)
        bin_chunk = None
        if head[:4] == GLB_MAGIC:
            text, bin_chunk = _glb(path, f, head, size)
        else:
            if size > MAX_JSON:
                raise fail(path, f"a {size / 2**20:.0f} MiB glTF JSON file; at most 256 MiB")
            text = head + f.read()
    from .. import budget

    budget.check(str(path), len(text) * JSON_BYTES, f"a {len(text) / 2**20:.1f} MiB glTF JSON")
    try:
        root = json.loads(text.decode("utf-8-sig"), object_hook=Json)
    except RecursionError:
        raise fail(path, "its JSON is nested too deeply to be glTF") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise fail(path, f"cannot read glTF (not JSON: {exc})") from None
    if not isinstance(root, Json):
        raise fail(path, "cannot read glTF (its JSON is not an object)")
    return Document(path, root, bin_chunk)


def _glb(path: Path, f: Any, head: bytes, size: int) -> tuple[bytes, tuple[int, int] | None]:
    """A GLB's JSON chunk, and (offset, length) of its binary chunk where it has one."""
    if len(head) < 12:
        raise fail(path, "a GLB file shorter than its 12-byte header")
    version, length = struct.unpack("<II", head[4:12])
    if version != 2:
        raise fail(path, f"a GLB container of version {version}; vkenv reads version 2 (glTF 2.0)")
    if length > size:
        raise fail(path, f"the GLB header declares {length} bytes; the file has {size}")
    chunk = f.read(8)
    if len(chunk) < 8:
        raise fail(path, "a GLB file with no JSON chunk")
    n, kind = struct.unpack("<II", chunk)
    if kind != GLB_JSON or 20 + n > length:
        raise fail(path, "the GLB's first chunk is not a JSON chunk inside the file")
    if n > MAX_JSON:
        raise fail(path, f"a {n / 2**20:.0f} MiB JSON chunk; at most 256 MiB")
    text = f.read(n)
    at = 20 + n
    bin_chunk = None
    if at + 8 <= length:
        f.seek(at)
        n2, kind2 = struct.unpack("<II", f.read(8))
        if kind2 == GLB_BIN:
            if at + 8 + n2 > length:
                raise fail(path, "the GLB's binary chunk reaches past the file")
            bin_chunk = (at + 8, n2)
    return text, bin_chunk
