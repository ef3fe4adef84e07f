"""KTX 2.0 cube maps (the Khronos container of the Vulkan ecosystem), uncompressed.

Read and written: 6 faces, any number of mip levels, formats rgba8 (UNORM), rgba8-srgb,
rgba16f and rgba32f, no supercompression. The layout follows the KTX 2.0 specification:
the 12-byte identifier, nine 32-bit header fields (vkFormat, typeSize, width, height,
depth 0, layers 0, faces 6, levels, supercompression 0), the index (data format
descriptor and key/value offsets), one (offset, length, uncompressed length) entry per
level, the basic data format descriptor, a ``KTXwriter`` key, and the level data, smallest
level first in the file, each level's six faces in layer order (+X, -X, +Y, -Y, +Z, -Z),
rows top to bottom as vkenv stores them.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ImageError, not_a_file

IDENTIFIER = bytes([0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A])
# vkFormat values of the formats vkenv reads and writes, with their channel type.
VK_FORMATS = {
    37: ("rgba8", np.uint8),
    43: ("rgba8-srgb", np.uint8),
    97: ("rgba16f", np.float16),
    109: ("rgba32f", np.float32),
}
FORMAT_CODES = {name: code for code, (name, _dtype) in VK_FORMATS.items()}
_HEADER = struct.Struct("<9I")
_INDEX = struct.Struct("<4I2Q")
_LEVEL = struct.Struct("<3Q")


def _dfd(fmt: str) -> bytes:
    """The basic data format descriptor of one of `FORMAT_CODES`' formats."""
    dtype = VK_FORMATS[FORMAT_CODES[fmt]][1]
    size = np.dtype(dtype).itemsize
    srgb = fmt == "rgba8-srgb"
    samples = []
    for i, channel in enumerate((0, 1, 2, 15)):  # R, G, B, A
        if dtype == np.uint8:
            qualifier = 0x10 if srgb and channel == 15 else 0  # sRGB alpha is linear
            lower, upper = 0, 255
        else:
            qualifier = 0xC0  # float, signed
            lower, upper = 0xBF800000, 0x3F800000  # -1.0f, 1.0f
        samples.append(
            struct.pack(
                "<HBB4BII",
                i * size * 8,
                size * 8 - 1,
                channel | qualifier,
                0,
                0,
                0,
                0,
                lower,
                upper,
            )
        )
    block_size = 24 + 16 * len(samples)
    body = struct.pack(
        "<IHH4B4B8B",
        0,  # vendor 0 (Khronos), descriptor type 0 (basic)
        2,  # version 2
        block_size,
        1,  # colour model RGBSDA
        1,  # primaries BT.709
        2 if srgb else 1,  # transfer: sRGB or linear
        0,  # straight alpha
        0,
        0,
        0,
        0,  # a 1x1x1x1 texel block
        4 * size,
        0,
        0,
        0,
        0,
        0,
        0,
        0,  # bytes in plane 0
    ) + b"".join(samples)
    return struct.pack("<I", 4 + len(body)) + body


def write_cube(
    path: str | Path, levels: list[np.ndarray], fmt: str, values: dict[str, str] | None = None
) -> Path:
    """Write a cube map: ``levels`` are (6, n, n, 4) arrays of level 0, 1, ... (each half
    the one before) in ``fmt``'s dtype (uint8 for rgba8 and rgba8-srgb); ``values`` are
    extra key/value pairs (a prefiltered map's roughness per level)."""
    from .images import atomic_write

    if fmt not in FORMAT_CODES:
        raise ImageError(f"{path}: KTX2 format {fmt!r}; expected one of {', '.join(FORMAT_CODES)}")
    dtype = VK_FORMATS[FORMAT_CODES[fmt]][1]
    data = [np.ascontiguousarray(np.asarray(lv).astype(dtype, copy=False)) for lv in levels]
    n = data[0].shape[1]
    for k, lv in enumerate(data):
        if lv.shape != (6, max(1, n >> k), max(1, n >> k), 4):
            raise ImageError(f"{path}: level {k} has shape {lv.shape}, not a halved cube")
    dfd = _dfd(fmt)
    kvd = b""
    for key, value in sorted({"KTXwriter": "vkenv", **(values or {})}.items()):
        pair = key.encode() + b"\x00" + value.encode() + b"\x00"
        kvd += struct.pack("<I", len(pair)) + pair
        kvd += b"\x00" * (-len(kvd) % 4)
    head = len(IDENTIFIER) + _HEADER.size + _INDEX.size + _LEVEL.size * len(data)
    dfd_offset = head
    kvd_offset = dfd_offset + len(dfd)
    offset = kvd_offset + len(kvd)
    align = np.dtype(dtype).itemsize * 4  # lcm(texel size, 4)
    placed: dict[int, int] = {}
    body = bytearray()
    for k in reversed(range(len(data))):  # smallest level first
        pad = -(offset + len(body)) % align
        body += b"\x00" * pad
        placed[k] = offset + len(body)
        body += data[k].tobytes()
    out = bytearray(IDENTIFIER)
    out += _HEADER.pack(FORMAT_CODES[fmt], np.dtype(dtype).itemsize, n, n, 0, 0, 6, len(data), 0)
    out += _INDEX.pack(dfd_offset, len(dfd), kvd_offset, len(kvd), 0, 0)
    for k, lv in enumerate(data):
        out += _LEVEL.pack(placed[k], lv.nbytes, lv.nbytes)
    out += dfd + kvd + body
    return atomic_write(Path(path), lambda p: p.write_bytes(bytes(out)))


def read_cube(path: str | Path) -> tuple[list[np.ndarray], str]:
    """The levels ((6, n, n, 4) arrays, level 0 first) and format of a KTX2 cube map.

    Only the header is read before the memory budget's word on the levels (and their
    conversion to float and upload, `vkenv.budget.ktx2_bytes`); then each level is read
    straight into its array, so a file padded past its levels is never read whole."""
    path = Path(path)
    if path.exists() and (kind := not_a_file(path)):
        raise ImageError(f"{path}: {kind}")
    try:
        with open(path, "rb") as f:
            return _read_cube(f, path, os.fstat(f.fileno()).st_size)
    except OSError as exc:
        raise ImageError(f"{path}: cannot read ({exc.strerror})") from None


def _read_cube(f: Any, path: Path, file_size: int) -> tuple[list[np.ndarray], str]:
    from . import budget

    raw = f.read(12 + _HEADER.size + _INDEX.size)
    if raw[:12] != IDENTIFIER:
        raise ImageError(f"{path}: not a KTX 2.0 file (no KTX2 identifier)")
    if len(raw) < 12 + _HEADER.size + _INDEX.size:
        raise ImageError(f"{path}: truncated KTX2 header")
    code, _type_size, w, h, depth, layers, faces, count, scheme = _HEADER.unpack_from(raw, 12)
    if scheme != 0:
        raise ImageError(f"{path}: KTX2 supercompression {scheme} is not supported")
    if code not in VK_FORMATS:
        raise ImageError(
            f"{path}: KTX2 vkFormat {code} is not supported; vkenv reads "
            + ", ".join(f"{n} ({c})" for c, (n, _) in VK_FORMATS.items())
        )
    if faces != 6 or w != h or depth > 1 or layers > 1:
        raise ImageError(
            f"{path}: not a cube map (faces {faces}, {w}x{h}, depth {depth}, layers {layers})"
        )
    if not 1 <= w <= 16384:
        raise ImageError(f"{path}: face size {w} outside [1, 16384]")
    fmt, dtype = VK_FORMATS[code]
    count = max(1, count)
    if count > 15:  # a 16384² face has 15 levels
        raise ImageError(f"{path}: {count} levels; a {w}² face has at most {w.bit_length()}")
    index = f.read(_LEVEL.size * count)
    if len(index) < _LEVEL.size * count:
        raise ImageError(f"{path}: truncated KTX2 level index")
    item = np.dtype(dtype).itemsize
    placed = []
    for k in range(count):
        off, length, _ = _LEVEL.unpack_from(index, _LEVEL.size * k)
        n = max(1, w >> k)
        want = 6 * n * n * 4 * item
        if length != want or off + length > file_size:
            raise ImageError(f"{path}: KTX2 level {k} holds {length} bytes, expected {want}")
        placed.append((off, n))
    budget.check(
        str(path),
        budget.ktx2_bytes(w, count, item),
        f"a KTX2 cube of {w}² faces ({fmt}, {count} levels)",
    )
    levels = []
    for off, n in placed:
        f.seek(off)
        a = np.fromfile(f, dtype, 6 * n * n * 4)
        if a.size != 6 * n * n * 4:
            raise ImageError(f"{path}: truncated KTX2 level of {n}² faces")
        levels.append(a.reshape(6, n, n, 4))
    return levels, fmt
