"""Image files: HDR and EXR codecs, clear errors for bad files, atomic writes."""

import numpy as np
import pytest

from vkenv import ImageError
from vkenv.images import encode_rgbe, read_image, read_rgbe, write_float, write_png


def test_rgbe_round_trip_within_its_8_bit_mantissa(tmp_path):
    rng = np.random.default_rng(4)
    a = (rng.random((7, 11, 3)) * 100).astype(np.float32)
    (tmp_path / "a.hdr").write_bytes(encode_rgbe(a))
    b = read_rgbe(tmp_path / "a.hdr")
    # RGBE shares one exponent per pixel: each channel is exact to 1/256 of the pixel's
    # largest channel (half a step of the 8-bit mantissa after the +0.5 reconstruction).
    assert np.all(np.abs(b - a) <= a.max(axis=2, keepdims=True) / 256 + 1e-6)


def test_rgbe_run_length_encoded_scanlines(tmp_path):
    w = 16
    # One scanline, new-style RLE: a run of 16 for each of R, G, B and E.
    line = bytes([2, 2, 0, w]) + bytes([128 + w, 128]) * 3 + bytes([128 + w, 129])
    (tmp_path / "r.hdr").write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 16\n" + line)
    img = read_rgbe(tmp_path / "r.hdr")
    # mantissa 128, exponent 129: (128 + 0.5) * 2^(129 - 136) = 1.00390625
    np.testing.assert_allclose(img, 1.00390625)


def test_exr_round_trip_is_exact(tmp_path):
    a = np.random.default_rng(5).normal(size=(6, 5, 3)).astype(np.float32) * 1e4
    write_float(tmp_path / "a.exr", a)
    assert np.array_equal(read_image(tmp_path / "a.exr"), a)


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("empty.png", b"", "cannot decode image"),
        ("trunc.png", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0", "cannot decode image"),
        ("noise.jpg", b"not a jpeg at all", "cannot decode image"),
        ("bad.hdr", b"P6 nope", "not a Radiance .hdr file"),
        ("trunc.hdr", b"#?RADIANCE\n\n-Y 4 +X 4\n\x01\x02", "truncated"),
        ("huge.hdr", b"#?RADIANCE\n\n-Y 100000 +X 100000\n", "exceeds"),
        ("bad.exr", b"\x76\x2f\x31\x01garbage", "cannot read OpenEXR file"),
    ],
)
def test_bad_files_give_one_clear_error(tmp_path, name, content, message):
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(ImageError) as err:
        read_image(p)
    assert str(err.value).startswith(str(p)) and message in str(err.value)
    assert "\n" not in str(err.value)


def test_png_with_absurd_declared_size_is_refused_before_decoding(tmp_path):
    import struct
    import zlib

    def chunk(kind, data):
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    ihdr = struct.pack(">IIBBBBB", 60000, 60000, 8, 2, 0, 0, 0)
    (tmp_path / "bomb.png").write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b"")
    )
    with pytest.raises(ImageError, match="exceeds"):
        read_image(tmp_path / "bomb.png")


def test_failed_write_leaves_existing_file_untouched_and_no_partial(tmp_path):
    out = tmp_path / "out.png"
    out.write_bytes(b"old")
    with pytest.raises(ValueError):
        write_png(out, np.zeros((4, 4, 3), np.float32))  # wrong dtype: refused
    assert out.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png"]


def test_writer_failure_midway_removes_the_temporary_file(tmp_path):
    from vkenv.images import atomic_write

    out = tmp_path / "x.npy"
    out.write_bytes(b"old")

    def explode(p):
        p.write_bytes(b"partial")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError):
        atomic_write(out, explode)
    assert out.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.npy"]


def test_output_path_that_is_a_directory(tmp_path):
    with pytest.raises(ImageError, match="is a directory"):
        write_png(tmp_path, np.zeros((2, 2, 3), np.uint8))


def test_written_files_get_normal_permissions(tmp_path):
    p = write_png(tmp_path / "a.png", np.zeros((2, 2, 3), np.uint8))
    assert p.stat().st_mode & 0o044  # readable by group/others as with open(), not 0600


def _png16(path, values, colour_type):
    """A PNG of 16 bits a channel (grey: colour type 0, RGB: 2), made without Pillow's
    writer (which cannot write 16-bit RGB): the truth the reader must give back."""
    import struct
    import zlib

    h, w = values.shape[:2]
    rows = values.astype(">u2").reshape(h, -1).tobytes()
    stride = len(rows) // h
    raw = b"".join(b"\0" + rows[i * stride : (i + 1) * stride] for i in range(h))

    def chunk(kind, body):
        return (
            struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
        )

    head = struct.pack(">IIBBBBB", w, h, 16, colour_type, 0, 0, 0)
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", head) + chunk(b"IDAT", zlib.compress(raw))
    path.write_bytes(data + chunk(b"IEND", b""))


@pytest.mark.parametrize("colour_type", [0, 2], ids=["grey", "rgb"])
def test_a_16_bit_png_reads_as_its_8_bit_copy(tmp_path, colour_type):
    """A 16-bit PNG (grey or RGB) gives the code values of its 8-bit copy (to within the
    rounding of 65535 / 255): 16-bit grey once came out almost white (clipped at 255)."""
    rng = np.random.default_rng(16)
    shape = (24, 40) if colour_type == 0 else (24, 40, 3)
    values = rng.integers(0, 65536, shape, dtype=np.uint16)
    _png16(tmp_path / "wide.png", values, colour_type)
    got = read_image(tmp_path / "wide.png").astype(int)
    want = np.rint(values / 257.0).astype(int)
    want = np.repeat(want[..., None], 3, axis=-1) if colour_type == 0 else want
    assert got.shape == (24, 40, 4) and (got[..., 3] == 255).all()
    assert np.abs(got[..., :3] - want).max() <= 1
