"""Encoding pictures into files: PNG (8- or 16-bit sRGB), JPEG (8-bit sRGB), Radiance
.hdr, OpenEXR, TIFF and .npy (linear float), each written atomically
(`vkenv.images.output`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import ImageError
from .output import OutputSet, write_file
from .read import FLOAT_OUTPUT_SUFFIXES

JPEG_QUALITY = 92  # Pillow's scale 1-95: 92 keeps a render's gradients free of banding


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


def _png_pixels(srgb: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(srgb)
    if a.dtype not in (np.uint8, np.uint16) or a.ndim != 3 or a.shape[2] not in (1, 3, 4):
        raise ValueError(f"write_png wants (H, W, 1|3|4) uint8 or uint16, got {a.shape} {a.dtype}")
    if a.shape[2] == 4 and np.all(a[..., 3] == np.iinfo(a.dtype).max):
        a = np.ascontiguousarray(a[..., :3])
    return a


# zlib level of PNG files (--png-level): 1 writes a 640x480 frame in about 8 ms, 162 KiB;
# 6 in 27 ms, 141 KiB (Pillow's encoder: 19 ms at 1, 42 ms at 6; benchmarks/bench_frames.py)
PNG_LEVEL = 1


def encode_png(srgb8: np.ndarray, level: int = PNG_LEVEL) -> bytes:
    """The PNG file of (H, W, 3 or 4) uint8 or uint16 sRGB pixels (8 or 16 bits a sample;
    alpha dropped when it is all opaque), or of (H, W, 1) grey values (depth, masks):
    every row filtered by Sub (each byte less the one a pixel before, which suits rendered
    gradients), deflated at zlib ``level``.
    numpy and zlib do the work without the GIL, so frames encode in worker threads while
    the next render. Any PNG reader decodes it (tests/test_frames.py holds it against Pillow's)."""
    import struct
    import zlib

    a = _png_pixels(srgb8)
    depth = 8 * a.dtype.itemsize
    h, w, c = a.shape
    if depth == 16:  # big-endian samples; the filter works on bytes, a pixel 2c bytes
        a = a.astype(">u2").view(np.uint8).reshape(h, w, 2 * c)
        c *= 2
    rows = a.reshape(h, w * c)
    data = np.empty((h, w * c + 1), np.uint8)
    data[:, 0] = 1  # filter type Sub
    data[:, 1 : c + 1] = rows[:, :c]
    np.subtract(rows[:, c:], rows[:, :-c], out=data[:, c + 1 :])

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(kind + body) & 0xFFFFFFFF
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", crc)

    channels = c // (depth // 8)
    colour_type = {1: 0, 3: 2, 4: 6}[channels]  # grey, RGB, RGBA
    header = struct.pack(">IIBBBBB", w, h, depth, colour_type, 0, 0, 0)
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
    jpeg_quality: int = JPEG_QUALITY,
) -> Path:
    """A picture as its suffix says: .exr, .npy or .tif linear float (with ``aovs``),
    .jpg 8-bit sRGB (alpha dropped: JPEG has none), else PNG (8 or 16 bits, as the
    pixels' dtype)."""
    suffix = Path(path).suffix.lower()
    if suffix in FLOAT_OUTPUT_SUFFIXES:
        return write_float(path, pixels, aovs, into=into)
    if suffix in (".jpg", ".jpeg"):
        return write_jpeg(path, pixels, into, jpeg_quality)
    return write_png(path, pixels, into, png_level)


def write_jpeg(
    path: str | Path, srgb8: np.ndarray, into: OutputSet | None = None, quality: int = JPEG_QUALITY
) -> Path:
    """Write (H, W, 3 or 4) uint8 sRGB pixels as a baseline JPEG of ``quality`` (1-95),
    without alpha."""
    from PIL import Image

    rgb = np.ascontiguousarray(np.asarray(srgb8)[..., :3])
    image = Image.fromarray(rgb, "RGB")
    return write_file(path, lambda p: image.save(p, "JPEG", quality=quality), into)


def png_bytes(srgb8: np.ndarray, level: int = PNG_LEVEL) -> bytes:
    """The PNG file of (H, W, 3 or 4) uint8 sRGB pixels, in memory (for ``-o -``)."""
    return encode_png(srgb8, level)


def write_float(
    path: str | Path,
    linear: np.ndarray | None,
    aovs: dict[str, np.ndarray] | None = None,
    into: OutputSet | None = None,
) -> Path:
    """Write (H, W, 3 or 4) linear float pixels, unclamped, as .npy, .exr or .tif
    (float32; a TIFF of 32-bit float samples, zlib-compressed);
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
        return write_file(path, _exr_saver(path, a, extra), into)
    if suffix in (".tif", ".tiff"):
        if extra:
            raise ImageError(f"{path}: AOV channels are written in .exr or .npy, not TIFF")
        return write_file(path, _tiff_saver(a), into)
    raise ImageError(f"{path}: float output must be one of {', '.join(FLOAT_OUTPUT_SUFFIXES)}")


def _exr_saver(path: Path, a: np.ndarray, extra: dict[str, np.ndarray]) -> Callable:
    """What writes (H, W, C) float32 ``a`` and the AOVs ``extra`` as a ZIP-compressed
    scanline EXR (R, G, B, A, then ``depth``, ``normal.X`` ...)."""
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

    return save_exr


def _tiff_saver(a: np.ndarray) -> Callable:
    """What writes (H, W, 3|4) float32 ``a`` as a zlib-compressed RGB(A) float TIFF."""
    import tifffile

    alpha = ("unassalpha",) if a.shape[-1] == 4 else None

    def save_tiff(p: Path) -> None:
        tifffile.imwrite(p, a, photometric="rgb", extrasamples=alpha, compression="zlib")

    return save_tiff
