"""Reading and writing image files: PNG/JPEG (sRGB), Radiance .hdr and OpenEXR (linear).

Every writer is atomic: data goes to a temporary file beside the target, which replaces the
target only once complete, so a failure never leaves a partial file or clobbers an old one.
A target with other hard links is overwritten in place once the new data is complete, so
its other names see the new file too (only a failure during that last copy could leave it
partial).
"""

from __future__ import annotations

import functools
import os
import re
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ImageError, MemoryBudgetError, not_a_file

LDR_SUFFIXES = (".png", ".jpg", ".jpeg")
HDR_SUFFIXES = (".hdr", ".exr")
FLOAT_OUTPUT_SUFFIXES = (".exr", ".npy")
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
    from . import budget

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


def _read_exr(path: Path) -> np.ndarray:
    import OpenEXR

    try:
        w, h = _exr_size(path)
        if w <= 0 or h <= 0 or w * h > MAX_PIXELS:
            raise ImageError(
                f"{path}: declared size {w}x{h} is empty or exceeds {MAX_PIXELS} pixels"
            )
        _check_decode(path, w, h, hdr=True)
        with OpenEXR.File(str(path)) as f:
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


def encode_rgbe(rgb: np.ndarray) -> bytes:
    """A flat (uncompressed) Radiance file for (H, W, 3) linear floats."""
    rgb = np.maximum(np.asarray(rgb, dtype=np.float64), 0.0)
    h, w = rgb.shape[:2]
    m = rgb.max(axis=2)
    mant, exp = np.frexp(m)
    scale = np.where(m > 1e-32, mant * 256.0 / np.where(m > 1e-32, m, 1.0), 0.0)
    out = np.zeros((h, w, 4), dtype=np.uint8)
    out[..., :3] = np.clip(rgb * scale[..., None], 0, 255).astype(np.uint8)
    out[..., 3] = np.where(m > 1e-32, exp + 128, 0).astype(np.uint8)
    header = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n".encode()
    return header + out.tobytes()


def check_writable(path: str | Path) -> Path:
    """Fail now, before any rendering, if ``path`` cannot be written as a file."""
    path = Path(path)
    if path.is_dir():
        raise ImageError(f"{path}: output path is a directory")
    if path.exists() and (kind := not_a_file(path)):
        raise ImageError(f"{path}: output exists and is {kind}")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ImageError(f"{path}: output folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ImageError(f"{path}: output folder {parent} is not writable")
    if path.exists() and not os.access(path, os.W_OK):
        raise ImageError(f"{path}: existing output file is not writable")
    return path


DURABILITY = ("set", "file", "none")


class OutputSet:
    """Output files written together: each to a temporary file beside its target, and all
    moved into place by `commit`, with signals held off while the names change, so a
    failure, Ctrl-C or SIGTERM leaves either every file or none, and never a temporary
    file. As a context manager it commits on success and discards on any exception.
    ``durability``: "set" (the default) flushes the files to disk once, when the set
    commits (one syncfs a file system, before the renames); "file" flushes each file as it
    is written; "none" leaves it to the operating system (a crash may lose the newest
    files, never leave half of one under its name). `write` may be called from several
    threads at once (frames encoded in workers); `commit` and `discard` from one."""

    def __init__(self, durability: str = "set") -> None:
        if durability not in DURABILITY:
            raise ValueError(f"durability must be one of {DURABILITY}, got {durability!r}")
        self.durability = durability
        self._pending: list[tuple[Path, Path]] = []
        self._lock = threading.Lock()

    def write(self, path: str | Path, write: Callable[[Path], None]) -> Path:
        """Call ``write(tmp_path)`` on a temporary file beside ``path`` (moved there by
        `commit`)."""
        from .signals import deferred

        path = check_writable(path)
        try:
            # the file made and its name listed with signals held off: a Ctrl-C between
            # the two would leave a temporary file that no discard knows of
            with deferred():
                fd, tmp = tempfile.mkstemp(
                    prefix=f".{path.name[:64]}.", suffix=".part" + path.suffix[:16], dir=path.parent
                )
                os.close(fd)
                tmp_path = Path(tmp)
                with self._lock:
                    self._pending.append((tmp_path, path))
        except OSError as exc:  # a folder that takes no new files (/proc, a full disk, ...)
            raise ImageError(f"{path}: cannot write ({exc.strerror or exc})") from None
        except BaseException:  # the held signal, delivered as the block ends
            self.discard()
            raise
        try:
            # mkstemp makes the file private; give it the mode of the file it replaces, or
            # the one a plain open() would have
            if path.is_file():
                os.chmod(tmp_path, path.stat().st_mode & 0o7777)
            else:
                os.chmod(tmp_path, 0o666 & ~_umask())
            write(tmp_path)
            if self.durability == "file":
                _fsync_path(tmp_path)
        except OSError as exc:
            self.discard()
            raise ImageError(f"{path}: cannot write ({exc.strerror or exc})") from None
        except BaseException:
            self.discard()
            raise
        return path

    def _flush(self) -> None:
        """Durability "set": every pending file on disk before any takes its name."""
        if self.durability != "set" or not self._pending:
            return
        folders = {tmp.parent for tmp, _ in self._pending}
        for folder in folders:
            if not _syncfs(folder):  # no syncfs here: each file of that folder
                for tmp, _ in self._pending:
                    if tmp.parent == folder:
                        _fsync_path(tmp)

    def commit(self) -> list[Path]:
        """Move every written file into place; returns the targets."""
        from .signals import deferred

        done = []
        try:
            self._flush()
            with deferred():
                for tmp, path in self._pending:
                    if path.is_file() and path.stat().st_nlink > 1:
                        _copy_into(tmp, path)  # keep the inode its other names share
                    else:
                        os.replace(tmp, path)
                    done.append(path)
        except OSError as exc:
            self.discard()
            raise ImageError(f"{exc.filename}: cannot write ({exc.strerror or exc})") from None
        except BaseException:  # a signal while the set is flushed: none of it lands
            self.discard()
            raise
        self._pending.clear()
        return done

    def discard(self) -> None:
        """Remove every temporary file not yet moved into place."""
        with self._lock:
            pending, self._pending = self._pending, []
        for tmp, _ in pending:
            tmp.unlink(missing_ok=True)

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, kind: object, *exc: object) -> None:
        if kind is None:
            self.commit()
        else:
            self.discard()


_UMASK_LOCK = threading.Lock()


def _umask() -> int:
    """The process's umask (read by setting it: under a lock, as threads may write)."""
    with _UMASK_LOCK:
        mask = os.umask(0)
        os.umask(mask)
    return mask


def _fsync_path(path: Path) -> None:
    with open(path, "rb+") as f:
        os.fsync(f.fileno())


@functools.cache
def _syncfs_call() -> Any:
    """libc's syncfs, looked up once (find_library runs ldconfig), or None."""
    import ctypes
    import ctypes.util

    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True).syncfs
    except (OSError, AttributeError):
        return None


def _syncfs(folder: Path) -> bool:
    """Flush the file system holding ``folder`` to disk (Linux's syncfs: one call for
    every file written there); False where there is no syncfs."""
    import ctypes

    syncfs = _syncfs_call()
    if syncfs is None:
        return False
    fd = os.open(folder, os.O_RDONLY)
    try:
        if syncfs(fd) != 0:
            err = ctypes.get_errno()
            raise OSError(err, os.strerror(err), str(folder))
    finally:
        os.close(fd)
    return True


def _copy_into(tmp: Path, path: Path) -> None:
    """Write the finished ``tmp`` over ``path`` in place, then remove it: a file with
    other hard links keeps them (a rename would leave them on the old contents)."""
    import shutil

    with open(tmp, "rb") as src, open(path, "r+b") as dst:
        dst.truncate(0)
        shutil.copyfileobj(src, dst, 1 << 20)
        dst.flush()
        os.fsync(dst.fileno())
    tmp.unlink()


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then move it into place."""
    with OutputSet() as out:
        return out.write(path, write)


def _png_pixels(srgb8: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(srgb8)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ValueError(f"write_png wants (H, W, 3|4) uint8, got {a.shape} {a.dtype}")
    if a.shape[2] == 4 and np.all(a[..., 3] == 255):
        a = np.ascontiguousarray(a[..., :3])
    return a


def write_file(
    path: str | Path, write: Callable[[Path], None], into: OutputSet | None = None
) -> Path:
    """``write(tmp_path)`` as one atomic file, or as a member of ``into``."""
    return atomic_write(path, write) if into is None else into.write(path, write)


# zlib level of PNG files (--png-level): 1 writes a 640x480 frame in about 8 ms, 162 KiB;
# 6 in 27 ms, 141 KiB (Pillow's encoder: 19 ms at 1, 42 ms at 6; benchmarks/bench_frames.py)
PNG_LEVEL = 1


def encode_png(srgb8: np.ndarray, level: int = PNG_LEVEL) -> bytes:
    """The PNG file of (H, W, 3 or 4) uint8 sRGB pixels (alpha dropped when it is all
    255): every row filtered by Sub (each byte less the one a pixel before, which suits
    rendered gradients), deflated at zlib ``level``. numpy and zlib do the work without
    the GIL, so frames encode in worker threads while the next render. Any PNG reader
    decodes it (tests/test_frames.py holds it against Pillow's)."""
    import struct
    import zlib

    a = _png_pixels(srgb8)
    h, w, c = a.shape
    rows = a.reshape(h, w * c)
    data = np.empty((h, w * c + 1), np.uint8)
    data[:, 0] = 1  # filter type Sub
    data[:, 1 : c + 1] = rows[:, :c]
    np.subtract(rows[:, c:], rows[:, :-c], out=data[:, c + 1 :])

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(kind + body) & 0xFFFFFFFF
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", w, h, 8, 6 if c == 4 else 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(data.tobytes(), level))
        + chunk(b"IEND", b"")
    )


def write_png(
    path: str | Path, srgb8: np.ndarray, into: OutputSet | None = None, level: int = PNG_LEVEL
) -> Path:
    """Write (H, W, 3 or 4) uint8 sRGB pixels as PNG (`encode_png`, zlib ``level`` 0-9);
    alpha is dropped when it is all 255. With ``into``, the file joins that `OutputSet`
    (in place when it commits)."""
    data = encode_png(srgb8, level)
    return write_file(path, lambda p: p.write_bytes(data), into)


def write_image(
    path: str | Path,
    pixels: np.ndarray,
    into: OutputSet | None = None,
    *,
    png_level: int = PNG_LEVEL,
    aovs: dict[str, np.ndarray] | None = None,
) -> Path:
    """A picture as its suffix says: .exr or .npy linear float (with ``aovs``), else PNG."""
    if Path(path).suffix.lower() in FLOAT_OUTPUT_SUFFIXES:
        return write_float(path, pixels, aovs, into=into)
    return write_png(path, pixels, into, png_level)


def png_bytes(srgb8: np.ndarray, level: int = PNG_LEVEL) -> bytes:
    """The PNG file of (H, W, 3 or 4) uint8 sRGB pixels, in memory (for ``-o -``)."""
    return encode_png(srgb8, level)


def write_float(
    path: str | Path,
    linear: np.ndarray | None,
    aovs: dict[str, np.ndarray] | None = None,
    into: OutputSet | None = None,
) -> Path:
    """Write (H, W, 3 or 4) linear float pixels, unclamped, as .npy or .exr (float32);
    alpha is kept where it is not 1 everywhere (a transparent background). ``aovs`` (name
    -> (H, W) or (H, W, 3) float arrays: depth, normal, ...) become extra EXR channels
    (``depth``, ``normal.X`` ...) or, in a .npy, extra channels after the colour's, in the
    order given. ``linear`` None: an EXR of the AOVs alone (a dataset's frame beside its
    PNG)."""
    path = Path(path)
    extra = {k: np.asarray(v, np.float32) for k, v in (aovs or {}).items()}
    suffix = path.suffix.lower()
    if linear is None:
        if suffix != ".exr" or not extra:
            raise ImageError(f"{path}: AOVs alone are written as .exr, and need one AOV")
        a = np.zeros((*next(iter(extra.values())).shape[:2], 0), np.float32)
    else:
        a = np.asarray(linear, dtype=np.float32)
        keep = a.shape[-1] == 4 and not np.all(a[..., 3] == 1.0)
        a = np.ascontiguousarray(a if keep else a[..., :3])
    if suffix == ".npy":
        planes = [a] + [v if v.ndim == 3 else v[..., None] for v in extra.values()]
        whole = np.ascontiguousarray(np.concatenate(planes, axis=-1))

        def save(p: Path) -> None:
            with open(p, "wb") as f:
                np.save(f, whole)

        return write_file(path, save, into)
    if suffix == ".exr":
        import OpenEXR

        channels = {c: np.ascontiguousarray(a[..., i]) for i, c in enumerate("RGBA"[: a.shape[-1]])}
        for name, v in extra.items():
            if v.ndim == 2:
                channels[name] = np.ascontiguousarray(v)
            else:
                for i, c in enumerate("XYZ"[: v.shape[-1]]):
                    channels[f"{name}.{c}"] = np.ascontiguousarray(v[..., i])

        def save_exr(p: Path) -> None:
            header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
            try:
                with OpenEXR.File(header, channels) as f:
                    f.write(str(p))
            except RuntimeError as exc:  # OpenEXR's own error for a failed write
                raise ImageError(f"{path}: cannot write ({exc})") from None

        return write_file(path, save_exr, into)
    raise ImageError(f"{path}: float output must be one of {', '.join(FLOAT_OUTPUT_SUFFIXES)}")
