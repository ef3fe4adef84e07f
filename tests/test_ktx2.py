"""KTX 2.0 cube maps: written and read back, read as an environment, and refused with one
line when they are not what vkenv reads."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from helpers import run_vkenv

from vkenv.errors import ImageError
from vkenv.ktx2 import IDENTIFIER, read_cube, write_cube


def _levels(n, dtype):
    rng = np.random.default_rng(0)
    out = []
    while True:
        a = rng.random((6, n, n, 4)) * (255 if dtype == np.uint8 else 8)
        out.append(a.astype(dtype))
        if n == 1:
            return out
        n //= 2


@pytest.mark.parametrize(
    "fmt,dtype",
    [
        ("rgba8-srgb", np.uint8),
        ("rgba8", np.uint8),
        ("rgba16f", np.float16),
        ("rgba32f", np.float32),
    ],
)
def test_round_trip_every_level_and_the_header_fields(tmp_path, fmt, dtype):
    levels = _levels(16, dtype)
    path = write_cube(tmp_path / "c.ktx2", levels, fmt, {"vkenv.roughness": "0,1"})
    raw = path.read_bytes()
    assert raw[:12] == IDENTIFIER
    code, type_size, w, h, depth, layers, faces, count, scheme = struct.unpack_from("<9I", raw, 12)
    assert (w, h, depth, layers, faces, count, scheme) == (16, 16, 0, 0, 6, 5, 0)
    assert code == {"rgba8-srgb": 43, "rgba8": 37, "rgba16f": 97, "rgba32f": 109}[fmt]
    assert type_size == np.dtype(dtype).itemsize
    # levels are stored smallest first, each at an offset aligned to the texel size
    offsets = [struct.unpack_from("<3Q", raw, 80 + 24 * k)[0] for k in range(5)]
    assert offsets == sorted(offsets, reverse=True)
    assert all(o % (4 * np.dtype(dtype).itemsize) == 0 for o in offsets)
    assert b"KTXwriter\x00vkenv\x00" in raw and b"vkenv.roughness\x000,1\x00" in raw
    got, got_fmt = read_cube(path)
    assert got_fmt == fmt and len(got) == 5
    assert all(np.array_equal(a, b) for a, b in zip(got, levels, strict=True))


def test_bad_files_are_refused_in_one_line(tmp_path):
    good = write_cube(tmp_path / "g.ktx2", _levels(4, np.uint8), "rgba8-srgb").read_bytes()
    cases = {
        "not.ktx2": (b"PNG", "no KTX2 identifier"),
        "short.ktx2": (good[:40], "truncated"),
        "cut.ktx2": (good[:-10], "level"),
        "bc7.ktx2": (good[:12] + struct.pack("<I", 145) + good[16:], "vkFormat 145"),
        "zstd.ktx2": (good[:44] + struct.pack("<I", 2) + good[48:], "supercompression 2"),
        "2d.ktx2": (good[:36] + struct.pack("<I", 1) + good[40:], "not a cube map"),
    }
    for name, (data, message) in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(ImageError, match=message):
            read_cube(tmp_path / name)


@pytest.mark.slow
@pytest.mark.vulkan
def test_bake_writes_what_the_renderer_reads(tmp_path):
    """vkenv bake's cube.ktx2 holds the GPU's own mip chain; rendering with it as the
    environment gives the same picture as the sky it was baked from; --faces writes every
    face of every level."""
    res = run_vkenv("bake", "--env-size", "32", "--faces", "-o", tmp_path / "b")
    assert res.returncode == 0, res.stderr
    cube, fmt = read_cube(tmp_path / "b" / "cube.ktx2")
    assert fmt == "rgba8-srgb" and len(cube) == 6 and cube[0].shape == (6, 32, 32, 4)
    pre, pre_fmt = read_cube(tmp_path / "b" / "prefiltered.ktx2")
    assert pre_fmt == "rgba16f" and len(pre) == 5
    assert (tmp_path / "b" / "cube" / "5" / "nz.png").is_file()
    assert (tmp_path / "b" / "prefiltered" / "4" / "px.exr").is_file()
    args = ["--size", "64x48", "-q"]
    a = run_vkenv("render", "--env", tmp_path / "b" / "cube.ktx2", *args, "-o", tmp_path / "a.png")
    b = run_vkenv("render", "--env-size", "32", *args, "-o", tmp_path / "b.png")
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def _read_dfd(raw: bytes) -> dict:
    """The basic data format descriptor of a KTX2 file, read by the Khronos Data Format
    specification's layout (not vkenv's writer): what an independent reader trusts."""
    import struct

    vk_format = struct.unpack_from("<I", raw, 12)[0]
    dfd_offset, dfd_length = struct.unpack_from("<2I", raw, 12 + 36)
    total = struct.unpack_from("<I", raw, dfd_offset)[0]
    word0, word1 = struct.unpack_from("<2I", raw, dfd_offset + 4)
    block = raw[dfd_offset + 4 :]
    model, primaries, transfer, flags = block[8:12]
    samples = []
    for i in range(((word1 >> 16) - 24) // 16):
        bit_offset, bit_length, channel = struct.unpack_from("<HBB", block, 24 + 16 * i)
        samples.append({"offset": bit_offset, "length": bit_length + 1,
                        "channel": channel & 0xF, "qualifiers": channel >> 4})  # fmt: skip
    return {
        "vk_format": vk_format, "total": total, "length": dfd_length,
        "vendor": word0 & 0x1FFFF, "type": word0 >> 17, "version": word1 & 0xFFFF,
        "block": word1 >> 16, "model": model, "primaries": primaries,
        "transfer": transfer, "flags": flags, "plane0": block[16], "samples": samples,
    }  # fmt: skip


KTX2_FORMATS = [
    ("rgba8", np.uint8),
    ("rgba8-srgb", np.uint8),
    ("rgba16f", np.float16),
    ("rgba32f", np.float32),
]


@pytest.mark.parametrize("fmt, dtype", KTX2_FORMATS)
def test_a_written_ktx2_declares_the_transfer_its_format_has(tmp_path, fmt, dtype):
    """By the KTX2 specification's rules: an _SRGB vkFormat declares the sRGB transfer
    (KHR_DF_TRANSFER_SRGB, 2) with a linear alpha sample, every other format linear (1);
    float samples are float and signed of the format's width; the block sizes add up.
    A reader that trusts the descriptor would decode a wrong transfer twice."""
    levels = [np.zeros((6, 4, 4, 4), dtype), np.zeros((6, 2, 2, 4), dtype)]
    write_cube(tmp_path / "c.ktx2", levels, fmt)
    d = _read_dfd((tmp_path / "c.ktx2").read_bytes())
    srgb = d["vk_format"] == 43
    assert srgb == (fmt == "rgba8-srgb")
    assert d["transfer"] == (2 if srgb else 1), d
    assert (d["vendor"], d["type"], d["version"], d["model"], d["primaries"]) == (0, 0, 2, 1, 1)
    assert d["block"] == 24 + 16 * 4 and d["total"] == d["length"] == 4 + d["block"]
    size = np.dtype(dtype).itemsize
    assert d["plane0"] == 4 * size
    assert [s["channel"] for s in d["samples"]] == [0, 1, 2, 15]
    for k, s in enumerate(d["samples"]):
        assert s["offset"] == 8 * size * k and s["length"] == 8 * size
        if dtype == np.uint8:  # sRGB: only alpha linear (qualifier bit 0x1 of the nibble)
            assert s["qualifiers"] == (0x1 if srgb and s["channel"] == 15 else 0), s
        else:  # float and signed
            assert s["qualifiers"] == 0xC, s
