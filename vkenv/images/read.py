"""Decoding image files: PNG/JPEG (sRGB, 16-bit read as 8-bit), Radiance .hdr and OpenEXR
(linear), each refused in one line before a decode the memory budget cannot hold.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..errors import ImageError, MemoryBudgetError, not_a_file

LDR_SUFFIXES = (".png", ".jpg", ".jpeg")


HDR_SUFFIXES = (".hdr", ".exr")


FLOAT_OUTPUT_SUFFIXES = (".exr", ".npy", ".tif", ".tiff")
# the float outputs that carry AOV channels beside the colour
AOV_OUTPUT_SUFFIXES = (".exr", ".npy")
# 8-bit sRGB outputs
EIGHT_BIT_SUFFIXES = (".png", ".jpg", ".jpeg")


# Refuse images whose header declares more pixels than this before decoding them.
MAX_PIXELS = 16384 * 8192


def read_image(path: str | Path) -> np.ndarray:
    """Read an image file.

    Returns
    -------
    (H, W, 4) uint8 sRGB-encoded for PNG/JPEG, or (H, W, 3) float32 linear for .hdr/.exr.
    """
    path = Path(path)
    if kind := not_a_file(path, "image file"):
        raise ImageError(f"{path}: {kind}")
    suffix = path.suffix.lower()
    if suffix in LDR_SUFFIXES:
        return _read_ldr(path)
    if suffix == ".hdr":
        return read_rgbe(path)
    if suffix == ".exr":
        return _read_exr(path)
    raise ImageError(
        f"{path}: unsupported image type {suffix!r}; expected one of "
        f"{', '.join(LDR_SUFFIXES + HDR_SUFFIXES)}"
    )


def image_size(path: str | Path) -> tuple[int, int]:
    """(width, height) an image file declares, from its header alone (nothing decoded):
    what the memory budget is asked about before a reader commits to the pixels."""
    path = Path(path)
    if kind := not_a_file(path, "image file"):
        raise ImageError(f"{path}: {kind}")
    suffix = path.suffix.lower()
    try:
        if suffix == ".hdr":
            with open(path, "rb") as f:
                h, w, _ = _rgbe_header(f.read(RGBE_HEADER_BYTES), path)
            return w, h
        if suffix == ".exr":
            return _exr_size(path)
        from PIL import Image

        with Image.open(path) as im:
            return im.size
    except ImageError:
        raise
    except Exception as exc:
        raise ImageError(f"{path}: cannot read the image's header ({exc})") from None


def _check_decode(path: Path, w: int, h: int, hdr: bool) -> None:
    """The memory budget's word on decoding a ``w`` x ``h`` image, before decoding it."""
    from .. import budget

    budget.check(str(path), budget.image_bytes(w, h, hdr), f"decoding a {w}x{h} image")


def _read_ldr(path: Path) -> np.ndarray:
    from PIL import Image

    try:
        with Image.open(path) as im:
            w, h = im.size
            if w * h > MAX_PIXELS:
                raise ImageError(f"{path}: declared size {w}x{h} exceeds {MAX_PIXELS} pixels")
            _check_decode(path, w, h, hdr=False)
            im.load()
            if im.mode in WIDE_MODES:
                return _wide_to_rgba8(np.asarray(im), im.mode)
            return np.asarray(im.convert("RGBA"))
    except (ImageError, MemoryBudgetError):
        raise
    except Exception as exc:  # Pillow raises OSError, SyntaxError, DecompressionBombError...
        raise ImageError(f"{path}: cannot decode image ({exc})") from None


# Pillow's modes of one channel wider than 8 bits (16-bit grayscale PNGs open as I;16 or
# I), with the value of full scale: its convert() to RGBA clips them at 255, so a 16-bit
# sky came out almost white.
WIDE_MODES = {"I;16": 65535, "I;16B": 65535, "I;16L": 65535, "I": 65535, "F": 1.0}


def _wide_to_rgba8(values: np.ndarray, mode: str) -> np.ndarray:
    """(H, W) grey of a wide mode -> (H, W, 4) uint8, the same sRGB code values scaled."""
    full = WIDE_MODES[mode]
    grey = np.rint(np.clip(values.astype(np.float32) / full, 0.0, 1.0) * 255).astype(np.uint8)
    out = np.empty((*grey.shape, 4), np.uint8)
    out[..., :3] = grey[..., None]
    out[..., 3] = 255
    return out


def _exr_size(path: Path) -> tuple[int, int]:
    """(width, height) of an OpenEXR file's data window, from its header."""
    import OpenEXR

    with OpenEXR.File(str(path), header_only=True) as f:
        lo, hi = f.header()["dataWindow"]
    return int(hi[0]) - int(lo[0]) + 1, int(hi[1]) - int(lo[1]) + 1


_OUTPUT_LOCK = threading.Lock()


@contextlib.contextmanager
def library_output_held() -> Iterator[None]:
    """What a C library prints to the process's stdout and stderr (file descriptors 1 and
    2) within the block held back: OpenEXR's own lines before its exception (a data
    window that lies about where its scanlines are printed a warning on stdout and a
    line on stderr, then the one-line error came). Given back after all when the block
    succeeds; dropped when it fails, for its exception says why. Other threads' output
    in that time is held with it (one block at a time)."""
    import tempfile

    with _OUTPUT_LOCK, tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
        os.dup2(out.fileno(), 1)
        os.dup2(err.fileno(), 2)
        ok = False
        try:
            yield
            ok = True
        finally:
            for fd, old in zip((1, 2), saved, strict=True):
                os.dup2(old, fd)
                os.close(old)
            if ok:
                for fd, held in ((1, out), (2, err)):
                    held.seek(0)
                    if text := held.read():
                        os.write(fd, text)


def _read_exr(path: Path) -> np.ndarray:
    import OpenEXR

    try:
        w, h = _exr_size(path)
        if w <= 0 or h <= 0 or w * h > MAX_PIXELS:
            raise ImageError(
                f"{path}: declared size {w}x{h} is empty or exceeds {MAX_PIXELS} pixels"
            )
        _check_decode(path, w, h, hdr=True)
        with library_output_held(), OpenEXR.File(str(path)) as f:
            channels = f.channels()
            if "RGB" in channels:
                rgb = np.asarray(channels["RGB"].pixels, dtype=np.float32)
            elif "RGBA" in channels:
                rgb = np.asarray(channels["RGBA"].pixels, dtype=np.float32)[..., :3]
            elif all(c in channels for c in "RGB"):
                rgb = np.stack([channels[c].pixels for c in "RGB"], -1).astype(np.float32)
            else:
                raise ImageError(f"{path}: no R, G, B channels (has {', '.join(channels)})")
    except (ImageError, MemoryBudgetError):
        raise
    except Exception as exc:
        raise ImageError(f"{path}: cannot read OpenEXR file ({exc})") from None
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ImageError(f"{path}: unexpected channel layout {rgb.shape}")
    return np.ascontiguousarray(rgb)


_RGBE_SIZE = re.compile(rb"^([-+])Y (\d+) ([-+])X (\d+)$")


def _rgbe_header(data: bytes, path: Path) -> tuple[int, int, int]:
    """(height, width, where the scanlines start) of a Radiance file that starts with
    ``data`` (its header fits in `RGBE_HEADER_BYTES`)."""
    if not (data.startswith(b"#?RADIANCE") or data.startswith(b"#?RGBE")):
        raise ImageError(f"{path}: not a Radiance .hdr file (missing '#?RADIANCE' header)")
    pos = 0
    size = None
    while size is None:
        end = data.find(b"\n", pos)
        if end < 0:
            raise ImageError(f"{path}: truncated header")
        line = data[pos:end].strip()
        pos = end + 1
        if line.startswith(b"FORMAT=") and line != b"FORMAT=32-bit_rle_rgbe":
            raise ImageError(f"{path}: unsupported format {line.decode(errors='replace')}")
        m = _RGBE_SIZE.match(line)
        if m:
            if m.group(1) != b"-" or m.group(3) != b"+":
                raise ImageError(f"{path}: only the standard '-Y h +X w' orientation is read")
            size = int(m.group(2)), int(m.group(4))
    h, w = size
    if h * w > MAX_PIXELS or h == 0 or w == 0:
        raise ImageError(f"{path}: declared size {w}x{h} is empty or exceeds {MAX_PIXELS} pixels")
    return h, w, pos


RGBE_HEADER_BYTES = 1 << 16


def read_rgbe(path: str | Path) -> np.ndarray:
    """Read a Radiance RGBE (.hdr) file, flat or run-length encoded; (H, W, 3) float32.
    Only as many bytes as the declared size can take are read (a file padded past its
    pixels is not read whole)."""
    path = Path(path)
    with open(path, "rb") as f:
        head = f.read(RGBE_HEADER_BYTES)
        h, w, pos = _rgbe_header(head, path)
        _check_decode(path, w, h, hdr=True)
        # the longest a scanline can be: run-length encoded with no run, a count byte for
        # every 128 values of each of its 4 channels, and its 4-byte start
        most = pos + h * (4 + 4 * (w + -(-w // 128)))
        data = head[:most] + f.read(max(0, most - len(head)))
    rgbe = _decode_rgbe_scanlines(data, pos, h, w, path)
    del data
    out = np.empty((h, w, 3), np.float32)
    step = max(1, (1 << 20) // w)  # a band of rows at a time: no full-size temporaries
    for y in range(0, h, step):
        band = rgbe[y : y + step]
        e = band[..., 3].astype(np.int32)
        scale = np.where(e > 0, np.ldexp(np.float32(1.0), e - 136), 0).astype(np.float32)
        half = np.where(e > 0, np.float32(0.5), np.float32(0.0))
        out[y : y + step] = (band[..., :3].astype(np.float32) + half[..., None]) * scale[..., None]
    return out


def _decode_rgbe_scanlines(data: bytes, pos: int, h: int, w: int, path: Path) -> np.ndarray:
    buf = np.frombuffer(data, dtype=np.uint8)
    out = np.empty((h, w, 4), dtype=np.uint8)
    for y in range(h):
        head = buf[pos : pos + 4]
        if len(head) < 4:
            raise ImageError(f"{path}: truncated at scanline {y} of {h}")
        if not (8 <= w < 32768 and head[0] == 2 and head[1] == 2 and not head[2] & 0x80):
            # Flat (uncompressed) pixels for the rest of the file.
            flat = buf[pos : pos + (h - y) * w * 4]
            if len(flat) < (h - y) * w * 4:
                raise ImageError(f"{path}: truncated at scanline {y} of {h}")
            out[y:] = flat.reshape(h - y, w, 4)
            return out
        if (int(head[2]) << 8 | int(head[3])) != w:
            raise ImageError(f"{path}: scanline {y} has a wrong length")
        pos += 4
        for c in range(4):
            x = 0
            while x < w:
                if pos >= len(buf):
                    raise ImageError(f"{path}: truncated at scanline {y} of {h}")
                n = int(buf[pos])
                pos += 1
                if n > 128:
                    n -= 128
                    if x + n > w or pos >= len(buf):
                        raise ImageError(f"{path}: corrupt run at scanline {y}")
                    out[y, x : x + n, c] = buf[pos]
                    pos += 1
                else:
                    if n == 0 or x + n > w or pos + n > len(buf):
                        raise ImageError(f"{path}: corrupt run at scanline {y}")
                    out[y, x : x + n, c] = buf[pos : pos + n]
                    pos += n
                x += n
    return out
