"""Hostile inputs to every reader, through the command line as a user gives them: each is
one line naming the file or field, exit 1, at once, nothing written, and (where the input
could make vkenv allocate) refused before the allocation, within the memory budget."""

from __future__ import annotations

import os

import pytest
from helpers import run_vkenv


def _refused(res, *words):
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.returncode == 1, res.stderr
    assert len(lines) == 1 and lines[0].startswith("vkenv: error: "), res.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


# -- sweeps ------------------------------------------------------------------------------


def _sweep_inputs(tmp_path):
    os.mkfifo(tmp_path / "fifo.toml")
    (tmp_path / "deep.toml").write_text("a = " + "[" * 600 + "]" * 600 + "\n")
    (tmp_path / "billion.toml").write_text("[cameras]\norbit = 1000000\nelevations = [0, 1]\n")
    envs = "".join("[[environments]]\nsource = 'sky'\n" for _ in range(1001))
    (tmp_path / "variants.toml").write_text(envs + "[cameras]\norbit = 1000\n")
    (tmp_path / "big.toml").write_bytes(b"# " + b"x" * (17 * 2**20) + b"\n")


@pytest.mark.parametrize(
    "sweep, words",
    [
        ("/dev/zero", ["/dev/zero", "a device"]),
        ("fifo.toml", ["fifo.toml", "a FIFO"]),
        (".", ["a folder"]),
        ("deep.toml", ["deep.toml", "nested too deeply"]),
        ("billion.toml", ["cameras.orbit", "2000000 cameras", "at most 1000000 frames"]),
        ("variants.toml", ["cameras.orbit", "1000 cameras"]),
        ("big.toml", ["big.toml", "MiB"]),
        ("missing.toml", ["missing.toml", "no such sweep file"]),
    ],
)
def test_a_hostile_sweep_is_one_line_at_once_and_makes_no_folder(tmp_path, sweep, words):
    """/dev/zero grew until MemoryError, a FIFO hung, a sweep nested 600 deep printed a
    3002-line RecursionError, and a sweep over the frame limit was refused only after
    every camera was made."""
    _sweep_inputs(tmp_path)
    res = run_vkenv("batch", sweep, "-o", "out", cwd=tmp_path, validation=False)
    _refused(res, *words)
    assert not (tmp_path / "out").exists()


def test_a_sweep_over_the_frame_limit_is_refused_before_a_camera_is_made(monkeypatch):
    from vkenv.batch import sweep as batch
    from vkenv.errors import SceneError

    made = []
    monkeypatch.setattr(batch, "_orbit_camera", lambda *a: made.append(a))
    sweep = {"cameras": {"orbit": 1_000_000, "elevations": [0.0] * 1000}}
    with pytest.raises(SceneError, match="1000000000 cameras"):
        batch.sweep_from_dict(sweep)
    assert not made


@pytest.mark.slow
def test_a_sweep_of_a_million_frames_has_the_orbits_cameras():
    """The documented maximum (10^6 frames) made no folder in 90 s: a camera's validation
    and the sweep's digest were the time (now 10 s on two cores; benchmarks/bench_limits.py
    is where such figures belong). Its cameras are the orbit's, in order."""
    import numpy as np

    from vkenv.batch import sweep_from_dict
    from vkenv.transforms import orbit

    sweep = sweep_from_dict({"cameras": {"orbit": 1_000_000}})
    assert len(sweep.frames) == 1_000_000
    cam = sweep.scenes[0].camera
    for k in (0, 1, 123_457, 999_999):
        want = orbit(cam.eye, cam.target, cam.up, 360.0 * k / 1_000_000)
        assert np.allclose(sweep.frames[k].camera.eye, want, atol=1e-12)


# -- environments and images -------------------------------------------------------------


def _peak_mib_of(fn):
    """``fn()``'s result (or exception) and the most memory Python allocated meanwhile
    (tracemalloc: numpy's arrays are counted)."""
    import tracemalloc

    tracemalloc.start()
    try:
        try:
            out = fn()
        except Exception as exc:  # the refusal is the result
            out = exc
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return out, peak / 2**20


def _ktx2_header(path, face, vk_format=109, levels=1, pad=0):
    """A KTX2 cube header declaring ``face``² faces of rgba32f (109), its level index
    pointing past the header, then ``pad`` zero bytes: the file can be small or sparse."""
    import struct

    from vkenv.ktx2 import IDENTIFIER

    item = 4 if vk_format == 109 else 1
    head = IDENTIFIER + struct.pack("<9I", vk_format, item, face, face, 0, 0, 6, levels, 0)
    head += struct.pack("<4I2Q", 0, 0, 0, 0, 0, 0)
    start = len(head) + 24 * levels
    size = 6 * face * face * 4 * item
    head += struct.pack("<3Q", start, size, size)
    with open(path, "wb") as f:
        f.write(head)
        f.truncate(start + size + pad)  # sparse: holds no disk space


@pytest.mark.parametrize("budget", ["300M"])
def test_big_environment_inputs_are_refused_before_they_are_read(tmp_path, monkeypatch, budget):
    """Under a 300 MiB budget: a KTX2 file of 16384² faces read 6 GiB before failing; six
    4096² faces passed one by one (1.26 GiB together); a (6, 4096, 4096, 3) numpy
    environment was never checked (+4.2 GiB). Each is now refused with one line naming it,
    having allocated almost nothing."""
    from PIL import Image

    from vkenv.envdata import host_environment
    from vkenv.environment import load_environment
    from vkenv.errors import MemoryBudgetError

    monkeypatch.setenv("VKENV_MEMORY_BUDGET", budget)
    _ktx2_header(tmp_path / "big.ktx2", 16384, vk_format=37)  # rgba8: 6 GiB of level 0
    faces = tmp_path / "faces"
    faces.mkdir()
    blank = Image.new("RGB", (4096, 4096))
    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        blank.save(faces / f"{name}.png", compress_level=1)
    array = _big_array()  # the caller's: only what vkenv adds is counted
    cases = {
        "KTX2": lambda: load_environment(str(tmp_path / "big.ktx2")),
        "six faces": lambda: load_environment(str(faces)),
        "numpy": lambda: host_environment(load_environment(array)),
    }
    for name, fn in cases.items():
        out, peak = _peak_mib_of(fn)
        assert isinstance(out, MemoryBudgetError), (name, out)
        assert "over the budget of 300 MiB" in str(out) and "\n" not in str(out)
        assert peak < 64, (name, peak)


def _big_array():
    import numpy as np

    return np.zeros((6, 4096, 4096, 3), np.float32)


def test_an_rgbe_file_padded_past_its_pixels_is_not_read_whole(tmp_path):
    """A 2x1 Radiance file followed by 512 MiB of zeros (sparse) was read whole: now the
    bytes its declared size can take, and the same pixels as unpadded."""
    import numpy as np

    from vkenv.images import encode_rgbe, read_rgbe

    rgb = np.array([[[1.0, 0.5, 0.25], [4.0, 2.0, 1.0]]], np.float32)
    (tmp_path / "a.hdr").write_bytes(encode_rgbe(rgb))
    with open(tmp_path / "padded.hdr", "wb") as f:
        f.write(encode_rgbe(rgb))
        f.truncate(512 * 2**20)
    plain = read_rgbe(tmp_path / "a.hdr")
    padded, peak = _peak_mib_of(lambda: read_rgbe(tmp_path / "padded.hdr"))
    assert np.array_equal(plain, padded) and peak < 1, peak


def test_two_files_naming_one_face_are_refused(tmp_path):
    """px.png beside PX.png: one was taken silently."""
    from PIL import Image

    from vkenv.environment import load_environment
    from vkenv.errors import ImageError

    for name in ("px", "PX", "nx", "py", "ny", "pz", "nz"):
        Image.new("RGB", (4, 4)).save(tmp_path / f"{name}.png")
    with pytest.raises(ImageError, match=r"face px is named by PX\.png, px\.png; keep one"):
        load_environment(str(tmp_path))


@pytest.mark.parametrize(
    "source, words",
    [
        ([[1.0]], ["environment array", "got shape (1, 1)"]),
        ([[1.0], [1.0, 2.0]], ["environment array", "not an array of numbers"]),
        (["px.png", 3, "py.png", "ny.png", "pz.png", "nz.png"], ["file names, not 3"]),
    ],
)
def test_environment_values_that_are_no_environment_are_one_error(source, words):
    """A list [[1.0]] as the environment gave a TypeError traceback."""
    from vkenv.environment import load_environment
    from vkenv.errors import ImageError

    with pytest.raises(ImageError) as e:
        load_environment(source)
    for w in words:
        assert w in str(e.value)


# -- meshes ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "obj, words",
    [
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 100000000000000000000000\n", ["m.obj"]),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", ["m.obj"]),
        ("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", ["m.obj", "NaN"]),
        ("", ["m.obj"]),
    ],
    ids=["index-1e23", "index-past-the-end", "nan", "empty"],
)
def test_a_bad_mesh_file_is_one_line(tmp_path, obj, words):
    """A face index of 1e23 gave an OverflowError traceback."""
    (tmp_path / "m.obj").write_text(obj)
    (tmp_path / "s.toml").write_text("[[objects]]\nmesh = 'm.obj'\n")
    res = run_vkenv("render", "s.toml", "--size", "16x12", "-o", "x.png", cwd=tmp_path)
    _refused(res, *words)
    assert not (tmp_path / "x.png").exists()


# -- fuzz: every reader on damaged files ---------------------------------------------------


def _valid_files(tmp_path):
    """One small valid file for each reader."""
    import numpy as np
    from PIL import Image

    from vkenv.images import encode_rgbe, write_float
    from vkenv.ktx2 import write_cube

    rng = np.random.default_rng(21)
    Image.fromarray(rng.integers(0, 255, (8, 16, 3), dtype=np.uint8)).save(tmp_path / "a.png")
    write_float(tmp_path / "a.exr", rng.random((8, 16, 3)).astype(np.float32))
    (tmp_path / "a.hdr").write_bytes(encode_rgbe(rng.random((8, 16, 3)).astype(np.float32)))
    write_cube(tmp_path / "a.ktx2", [rng.random((6, 4, 4, 4)).astype(np.float16)], "rgba16f")
    (tmp_path / "a.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\n")
    (tmp_path / "a.toml").write_text(
        "[camera]\neye = [0, 0.5, 3]\n[environment]\nsource = 'sky'\nsize = 8\n"
        "[[objects]]\nshape = 'sphere'\n[objects.material]\nmodel = 'lod'\nlod = 1\n"
    )
    (tmp_path / "s.toml").write_text("[cameras]\norbit = 3\n[[materials]]\nmodel = 'mirror'\n")


def _readers():
    from vkenv.batch import load_sweep
    from vkenv.geometry import load_mesh
    from vkenv.images import read_image
    from vkenv.ktx2 import read_cube
    from vkenv.scenefile import load_scene

    return {
        "a.png": read_image,
        "a.exr": read_image,
        "a.hdr": read_image,
        "a.ktx2": read_cube,
        "a.obj": load_mesh,
        "a.toml": load_scene,
        "s.toml": load_sweep,
    }


@pytest.mark.parametrize("name", list(_readers()))
def test_every_reader_on_damaged_files_reads_or_refuses_in_one_line(tmp_path, name):
    """Each file cut short at 12 points and with bytes flipped in 24 ways (seeded): the
    reader returns or raises vkenv's own error, one line naming the file; never another
    exception, never a traceback."""
    import random

    from vkenv.errors import VkenvError

    _valid_files(tmp_path)
    reader = _readers()[name]
    good = (tmp_path / name).read_bytes()
    reader(tmp_path / name)  # the valid file reads
    rng = random.Random(name)
    damaged = [good[: rng.randrange(len(good))] for _ in range(12)]
    for _ in range(24):
        b = bytearray(good)
        for _ in range(rng.choice((1, 3, 8))):
            b[rng.randrange(len(b))] = rng.randrange(256)
        damaged.append(bytes(b))
    bad = tmp_path / f"bad{name[1:]}" if not name.startswith("s.") else tmp_path / "bad_s.toml"
    for data in damaged:
        bad.write_bytes(data)
        try:
            reader(bad)
        except VkenvError as exc:
            text = str(exc)
            assert "\n" not in text and bad.name in text, text
