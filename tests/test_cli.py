"""The command line, run as a user runs it: a subprocess, its exit code and its output."""

import os
import subprocess
import sys

import numpy as np
import pytest
from helpers import run_vkenv
from PIL import Image

from vkenv.environment import assets_dir

pytestmark = pytest.mark.vulkan

vkenv = run_vkenv


def test_default_render_writes_a_png(tmp_path):
    res = vkenv("render", "--validation", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "validation:" not in res.stderr
    with Image.open(tmp_path / "render.png") as im:
        img = np.asarray(im)
    assert img.shape == (480, 640, 3)
    assert img.std() > 20  # a picture, not a flat fill


def test_scene_file_and_flags(tmp_path):
    out = tmp_path / "small.png"
    res = vkenv(
        "render",
        assets_dir() / "scenes" / "default.toml",
        "-o",
        out,
        "--size",
        "96x64",
        "--env",
        "sky-hdr",
        "--material",
        "lod",
        "--lod",
        "3",
        "--kr",
        "copper",
        "--samples",
        "1",
        "--exposure",
        "0.5",
        "--validation",
    )
    assert res.returncode == 0, res.stderr
    with Image.open(out) as im:
        assert im.size == (96, 64)
    assert "wrote" in res.stdout


def test_float_output(tmp_path):
    res = vkenv("render", "--size", "40x30", "--env", "sky-hdr", "-o", tmp_path / "a.npy")
    assert res.returncode == 0, res.stderr
    a = np.load(tmp_path / "a.npy")
    assert a.shape == (30, 40, 3) and a.dtype == np.float32


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("[camera\n", "bad.toml: TOML syntax error"),
        ("[render]\nwidht = 5\n", "render: unknown key 'widht' (did you mean 'width'?)"),
        ("[[objects]]\nmaterial = { roughness = 2 }\n", "objects[0].material.roughness"),
        ('[environment]\nsource = "missing.hdr"\n', "missing.hdr: no such image file"),
    ],
)
def test_bad_scene_is_one_line_and_leaves_output_untouched(tmp_path, content, message):
    scene = tmp_path / "bad.toml"
    scene.write_text(content)
    out = tmp_path / "out.png"
    out.write_bytes(b"precious")
    res = vkenv("render", scene, "-o", out)
    assert res.returncode == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vkenv: error: ") and message in lines[0]
    assert "Traceback" not in res.stderr
    assert out.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "out.png"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["-o", "{tmp}"], "is a directory"),
        (["-o", "/proc/vkenv-none/x.png"], "cannot make the output folder /proc/vkenv-none"),
        (["-o", "{tmp}/x.bmp"], "output type '.bmp' not supported"),
        (["--kr", "1,2"], "--kr: must be a list of 3 numbers"),
        (["--kr", "gold,x"], "--kr: expected a preset"),
        (["--roughness", "-1"], "roughness: must be in [0, 1]"),
        (["--size", "0x10"], "--size: must be in [1, 16384]"),
        (["--eye", "0,0"], "--eye: must be a list of 3 numbers"),
        (["--eye", "0,0,4", "--target", "0,0,4"], "target: eye and target are the same point"),
        (["--env", "nowhere"], "not a procedural environment"),
        (["--device", "99"], "device index 99 out of range"),
    ],
)
def test_bad_flags(tmp_path, args, message):
    res = vkenv("render", *[a.replace("{tmp}", str(tmp_path)) for a in args])
    assert res.returncode == 1, res.stdout
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_devices_lists_lavapipe_as_used():
    res = vkenv("devices")
    assert res.returncode == 0, res.stderr
    assert any(line.startswith("* ") and "llvmpipe" in line for line in res.stdout.splitlines())


@pytest.mark.slow
def test_turntable_numbered_frames_and_animation(tmp_path):
    def turntable(out):
        return vkenv(
            "render", "--size", "48x36", "--samples", "1", "--turntable", "3", "-o", tmp_path / out
        )

    res = turntable("spin.png")
    assert res.returncode == 0, res.stderr
    frames = sorted(p.name for p in tmp_path.iterdir())
    assert frames == ["spin_0000.png", "spin_0001.png", "spin_0002.png"]
    res = turntable("spin.gif")
    assert res.returncode == 0, res.stderr
    with Image.open(tmp_path / "spin.gif") as im:
        assert im.n_frames == 3


@pytest.mark.slow
def test_animations_keep_the_colours_of_the_frames(tmp_path):
    """The GIF shares one palette over all frames, dithered: averaged over 4x4 blocks (what
    the eye sees of dithering) no block of any frame is more than 8/255 from the PNG frame
    (a per-frame median-cut palette was 60/255 off on the thin coloured posts); the WebP is
    lossless, equal to the PNG frames byte for byte."""
    from PIL import ImageSequence

    def run(out):
        res = vkenv("render", "--size", "96x72", "--turntable", "6", "-q", "-o", tmp_path / out)
        assert res.returncode == 0, res.stderr

    run("f/p.png")
    run("spin.gif")
    run("spin.webp")
    png = [
        np.asarray(Image.open(tmp_path / f"f/p_{i:04d}.png").convert("RGB"), float)
        for i in range(6)
    ]

    def frames(name):
        with Image.open(tmp_path / name) as im:
            return [np.asarray(f.convert("RGB"), float) for f in ImageSequence.Iterator(im)]

    def blocks(a):
        return a.reshape(18, 4, 24, 4, 3).mean(axis=(1, 3))

    gif, webp = frames("spin.gif"), frames("spin.webp")
    assert len(gif) == len(webp) == 6
    assert max(np.abs(blocks(g) - blocks(p)).max() for g, p in zip(gif, png, strict=True)) <= 8
    assert all(np.array_equal(w, p) for w, p in zip(webp, png, strict=True))


@pytest.mark.parametrize("fps", ["0", "-5", "nan", "inf"])
def test_bad_fps_is_refused_before_rendering(tmp_path, fps):
    res = vkenv("render", "--turntable", "3", "--fps", fps, "-o", tmp_path / "s.gif")
    assert res.returncode == 1 and "--fps" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "s.gif").exists()


def _device(index, type_, name, reasons=()):
    from vkenv.gpu.devices import DeviceInfo

    return DeviceInfo(index, name, type_, "1.3", 0, True, tuple(reasons), (1, 4))


def test_a_real_gpu_is_preferred_to_lavapipe_unless_one_is_named(monkeypatch):
    from vkenv.errors import GpuError
    from vkenv.gpu.devices import choose_device

    monkeypatch.delenv("VKENV_DEVICE", raising=False)
    lavapipe = _device(0, "CPU", "llvmpipe (LLVM 15)")
    igpu = _device(1, "integrated GPU", "Intel Iris")
    dgpu = _device(2, "discrete GPU", "NVIDIA H100")
    broken = _device(3, "discrete GPU", "Old GPU", ["Vulkan 1.0 < 1.1"])
    assert choose_device([lavapipe, igpu, dgpu, broken], None) is dgpu
    assert choose_device([lavapipe, igpu], None) is igpu
    assert choose_device([lavapipe, broken], None) is lavapipe
    assert choose_device([lavapipe, dgpu], "llvm") is lavapipe
    monkeypatch.setenv("VKENV_DEVICE", "0")
    assert choose_device([lavapipe, dgpu], None) is lavapipe
    with pytest.raises(GpuError, match="cannot be used"):
        choose_device([lavapipe, broken], "1")


@pytest.mark.vulkan
def test_devices_lists_the_sample_counts_and_help_opens_no_device():
    """`render --help` opened a Vulkan instance to name the device's sample counts
    (imports and a device: most of its start-up); `vkenv devices` lists them now."""
    from vkenv.gpu.devices import choose_device, list_devices

    dev = choose_device(list_devices(), None)
    res = vkenv("devices")
    assert res.returncode == 0
    assert f"samples {', '.join(map(str, dev.sample_counts))}]" in res.stdout
    res = vkenv("render", "--help")
    assert res.returncode == 0 and "'vkenv devices' lists the counts" in " ".join(
        res.stdout.split()
    )
    code = (
        "import contextlib, io, sys\nfrom vkenv.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "    main(['render', '--help'])\n"
        "print(sorted(m for m in sys.modules if m.startswith(('vkenv.gpu', 'vulkan'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.stdout.strip() == "[]", (out.stdout[-300:], out.stderr[-300:])


@pytest.mark.vulkan
def test_plan_refuses_samples_the_device_cannot_do():
    from vkenv.gpu.devices import choose_device, list_devices

    dev = choose_device(list_devices(), None)
    bad = next(s for s in (1, 2, 4, 8) if s not in dev.sample_counts)
    res = vkenv("plan", "--samples", str(bad))
    assert res.returncode == 1
    assert f"it supports {list(dev.sample_counts)}" in res.stderr


@pytest.mark.slow
@pytest.mark.vulkan
def test_env_flag_paths_are_relative_to_the_current_folder(tmp_path):
    """`--env studio.png` with no scene file reads ./studio.png (it used to look in the
    package's scene folder); a scene file's own source stays relative to the scene file."""
    rgb = (np.random.default_rng(1).random((16, 32, 3)) * 255).astype(np.uint8)
    Image.fromarray(rgb).save(tmp_path / "studio.png")
    res = vkenv("render", "--env", "studio.png", "--size", "24x24", "-o", "o.png", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    (tmp_path / "scenes").mkdir()
    Image.fromarray(rgb[::-1]).save(tmp_path / "scenes" / "studio.png")
    (tmp_path / "scenes" / "s.toml").write_text('[environment]\nsource = "studio.png"\n')
    res = vkenv("render", "scenes/s.toml", "--size", "24x24", "-o", "p.png", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    a = np.asarray(Image.open(tmp_path / "o.png"))
    b = np.asarray(Image.open(tmp_path / "p.png"))
    assert not np.array_equal(a, b)  # each read its own file


def test_a_closed_pipe_ends_quietly(tmp_path):
    import subprocess
    import sys

    p = subprocess.run(
        f"{sys.executable} -m vkenv.cli render --help | head -1",
        shell=True,
        capture_output=True,
        text=True,
        check=False,
    )
    assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr


@pytest.mark.slow
@pytest.mark.vulkan
def test_png_to_standard_output_is_the_file_it_would_write(tmp_path):
    import subprocess
    import sys

    piped = subprocess.run(
        [sys.executable, "-m", "vkenv.cli", "render", "--size", "40x30", "-o", "-"],
        capture_output=True,
        check=False,
    )
    assert piped.returncode == 0 and piped.stdout[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"wrote a PNG to standard output" in piped.stderr
    res = vkenv("render", "--size", "40x30", "-o", tmp_path / "x.png")
    assert res.returncode == 0
    (tmp_path / "piped.png").write_bytes(piped.stdout)
    a = np.asarray(Image.open(tmp_path / "piped.png"))
    assert np.array_equal(a, np.asarray(Image.open(tmp_path / "x.png")))
    res = vkenv("render", "--turntable", "2", "-o", "-")
    assert res.returncode == 1 and "not with --turntable" in res.stderr


@pytest.mark.vulkan
# imageio-ffmpeg's reader leaves its ffmpeg pipes to the garbage collector
@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::ResourceWarning")
def test_mp4_turntable_decodes_to_the_frames(tmp_path):
    """An odd-sized MP4 (padded to even for yuv420p): as many frames as asked, the size
    padded by one, and each decoded frame within 6/255 on average of the PNG frame
    (measured 4.5 at 63x47: half-resolution chroma at every edge of so small a picture,
    and the YUV round trip's rounding)."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    res = vkenv("render", "--size", "63x47", "--turntable", "4", "-q", "-o", tmp_path / "s.mp4")
    assert res.returncode == 0, res.stderr
    res = vkenv("render", "--size", "63x47", "--turntable", "4", "-q", "-o", tmp_path / "f/p.png")
    reader = imageio_ffmpeg.read_frames(str(tmp_path / "s.mp4"))
    meta = next(reader)
    assert tuple(meta["size"]) == (64, 48) and meta["fps"] == 24
    frames = [np.frombuffer(f, np.uint8).reshape(48, 64, 3)[:47, :63] for f in reader]
    reader.close()
    assert len(frames) == 4
    for i, f in enumerate(frames):
        png = np.asarray(Image.open(tmp_path / f"f/p_{i:04d}.png").convert("RGB"), float)
        assert np.abs(f.astype(float) - png).mean() < 6


@pytest.mark.vulkan
@pytest.mark.slow
def test_long_work_shows_progress_on_a_terminal_only(tmp_path):
    """A procedural sky and its prefilter: on a terminal a bar for each appears on stderr
    (at once: VKENV_PROGRESS_DELAY=0, where a user's bar waits a second, so the work can be
    small); with --quiet, or with stderr not a terminal, nothing does."""
    import os
    import subprocess
    import sys

    from helpers import Terminal

    def run(*extra):
        said = Terminal()
        args = ["render", "--env", "sky-hdr", "--env-size", "128", "--size", "48x36"]
        args += ["--material", "prefiltered", "--roughness", "0.5", "--prefilter-samples", "64"]
        p = subprocess.Popen(
            [sys.executable, "-m", "vkenv.cli", *args, *extra, "-o", tmp_path / "p.png"],
            stdout=subprocess.DEVNULL,
            stderr=said.slave,
            env={**os.environ, "VKENV_PROGRESS_DELAY": "0"},
        )
        said.start()
        p.wait(timeout=300)
        return p.returncode, said.close()

    rc, text = run()
    assert rc == 0, text
    assert "vkenv: sky sky-hdr 128²" in text and "vkenv: prefilter" in text
    rc, text = run("-q")
    assert rc == 0 and "vkenv:" not in text
    res = vkenv("render", "--env-size", "128", "--size", "48x36", "-o", tmp_path / "q.png",
                env={**os.environ, "VKENV_PROGRESS_DELAY": "0"})  # fmt: skip
    assert res.returncode == 0 and "it/s" not in res.stderr and "row/s" not in res.stderr


@pytest.mark.slow
@pytest.mark.vulkan
def test_aov_channels_in_exr_and_npy(tmp_path):
    import OpenEXR

    res = vkenv("render", "--size", "48x36", "--aov", "all", "-o", tmp_path / "a.exr")
    assert res.returncode == 0, res.stderr
    names = set(OpenEXR.File(str(tmp_path / "a.exr")).channels())
    assert {"RGBA", "depth", "object", "normal.X", "direction.Z"} <= names
    res = vkenv("render", "--size", "48x36", "--aov", "depth,object", "-o", tmp_path / "a.npy")
    assert res.returncode == 0, res.stderr
    assert np.load(tmp_path / "a.npy").shape == (36, 48, 5)  # rgb, depth, object
    bad = vkenv("render", "--aov", "depth", "-o", tmp_path / "a.png")
    assert bad.returncode == 1 and "--aov" in bad.stderr
    bad = vkenv("render", "--aov", "zbuffer", "-o", tmp_path / "b.exr")
    assert bad.returncode == 1 and "zbuffer" in bad.stderr


def test_bash_completion_completes_commands_flags_and_choices(tmp_path):
    import subprocess

    res = vkenv("completion", "bash")
    assert res.returncode == 0
    script = tmp_path / "c.sh"
    script.write_text(res.stdout)

    def complete(*words):
        line = " ".join(f'"{w}"' for w in words)
        cmd = (
            f"source {script}; COMP_WORDS=({line}); COMP_CWORD={len(words) - 1}; _vkenv; "
            'echo "${COMPREPLY[@]}"'
        )
        out = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, check=True)
        return out.stdout.split()

    assert "render" in complete("vkenv", "re")
    assert "--material" in complete("vkenv", "render", "--mat")
    assert "prefiltered" in complete("vkenv", "render", "--material", "")
    assert "mitsuba" in complete("vkenv", "render", "--env-convention", "mi")


def _one_line_failure(res):
    """A command that failed with one line on stderr, no traceback."""
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.returncode == 1 and len(lines) == 1, res.stderr
    assert lines[0].startswith("vkenv: error: "), lines
    return lines[0]


@pytest.mark.vulkan
def test_png_to_a_reader_that_stops_early_is_an_error():
    """`vkenv render -o - | head -c 10`: the pipe takes the whole PNG, but its reader
    leaves with most of it unread: one line and exit 1, not 'wrote a PNG'."""
    import subprocess
    import sys

    cmd = f"{sys.executable} -m vkenv.cli render --size 320x240 -o - | head -c 10 >/dev/null"
    res = subprocess.run(
        ["bash", "-c", cmd + "; exit ${PIPESTATUS[0]}"], capture_output=True, text=True
    )
    assert "unread" in _one_line_failure(res) or "reader closed" in res.stderr


@pytest.mark.parametrize(
    "args, redirect",
    [
        (["render", "--size", "40x30", "-o", "-"], ">&-"),
        pytest.param(
            ["render", "--size", "40x30", "-o", "-"], ">/dev/full", marks=pytest.mark.vulkan
        ),
        (["completion", "bash"], ">/dev/full"),
        (["completion", "bash"], ">&-"),
    ],
    ids=["png-closed", "png-full", "completion-full", "completion-closed"],
)
def test_standard_output_closed_or_full_is_one_line(args, redirect):
    import shlex
    import subprocess
    import sys

    cmd = " ".join([sys.executable, "-m", "vkenv.cli", *map(shlex.quote, args), redirect])
    res = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True)
    assert "standard output" in _one_line_failure(res)


@pytest.mark.vulkan
def test_a_shorter_turntable_replaces_an_older_one_in_its_folder(tmp_path):
    """Four frames over an older six: frames 4 and 5 of the old one stayed beside the new
    ones, and a reader of the folder took them as part of it. Other files stay."""
    out = tmp_path / "t" / "spin.png"
    out.parent.mkdir()
    for i in range(6):
        (out.parent / f"spin_{i:04d}.png").write_bytes(b"old frame")
    (out.parent / "spin_notes.png").write_bytes(b"not a frame")
    (out.parent / "other_0007.png").write_bytes(b"another turntable")
    res = run_vkenv("render", "--size", "24x18", "--turntable", "4", "-o", out)
    assert res.returncode == 0, res.stderr
    names = sorted(p.name for p in out.parent.iterdir())
    assert names == ["other_0007.png", "spin_0000.png", "spin_0001.png", "spin_0002.png",
                     "spin_0003.png", "spin_notes.png"]  # fmt: skip
    assert all((out.parent / f"spin_{i:04d}.png").read_bytes()[:4] == b"\x89PNG" for i in range(4))
    assert "removed 2 frames of an older turntable" in res.stderr


@pytest.mark.parametrize("given", ["sky.png", "./sky.png", "link.png"])
def test_an_output_that_is_an_input_is_refused_and_kept(tmp_path, given):
    """`--env sky.png -o sky.png` overwrote the sky with its own picture; through another
    spelling or a hard link it is the same file."""
    Image.new("RGB", (64, 32), (40, 80, 160)).save(tmp_path / "sky.png")
    os.link(tmp_path / "sky.png", tmp_path / "link.png")
    before = (tmp_path / "sky.png").read_bytes()
    res = run_vkenv("render", "--env", "sky.png", "--size", "16x12", "-o", given, cwd=tmp_path)
    assert res.returncode == 1 and "is an input of this render" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert (tmp_path / "sky.png").read_bytes() == before


MISTAKES = [
    (["render", "--sizee", "10x10"], "unknown flag --sizee; did you mean --size?"),
    (["rendr"], "did you mean 'render'?"),
    (["render", "--material", "mirorr"], "--material: 'mirorr' is not one of"),
    (["render", "--material", "mirorr"], "did you mean 'mirror'?"),
    (["render", "--size", "abc"], "--size"),
    (["render", "--kr", "gol"], "did you mean 'gold'?"),
    (["batch"], "sweep"),
    (["render", "--env-up", "z"], "--env-up"),
    (["render", "--roughness"], "--roughness: expected one argument"),
    (["plan", "--samples", "3x"], "--samples"),
    (["render", "--roughness", "2"], "--roughness"),
    (["render", "--fov", "0"], "--fov"),
    (["render", "--eye", "1,2"], "--eye"),
    (["render", "--tonemap", "acse"], "did you mean 'aces'?"),
    (["render", "--turntable", "0"], "--turntable"),
    (["render", "--metallic", "1.5"], "--metallic"),
    (["accuracy", "--methods", "lood"], "--methods"),
    (["render", "--env", "nosuchsky"], "nosuchsky"),
    (["render", "-o", "out.bmp"], "out.bmp"),
    (["completion", "fsh"], "'fsh' is not one of"),
    (["render", "--camera", "front"], "--camera"),
    (["plan", "--bogus"], "vkenv plan: error: unknown flag --bogus"),
]


@pytest.mark.parametrize(("argv", "said"), MISTAKES, ids=[" ".join(a) for a, _ in MISTAKES])
def test_a_mistake_is_one_line_naming_it_and_exit_status_1(argv, said, capsys, tmp_path):
    """Typical mistakes on the command line — a misspelt flag, command or value, a missing
    or malformed value, one out of range, an unknown output format — each one line on
    stderr naming the flag (with "did you mean" where one is near) and exit status 1, the
    status of every error; nothing on stdout."""
    import os

    from vkenv.cli import main

    old = os.getcwd()
    os.chdir(tmp_path)
    try:
        try:
            status = main(argv)
        except SystemExit as exc:
            status = exc.code
    finally:
        os.chdir(old)
    out, err = capsys.readouterr()
    assert status == 1, (status, err)
    assert err.count("\n") == 1 and err.startswith("vkenv"), err
    assert said in err, err
    assert out == ""
    assert not list(tmp_path.iterdir())


def _png16(path) -> np.ndarray:
    """A 16-bit RGB(A) PNG decoded here (Pillow reads such files as 8-bit): every filter
    type of the specification, (H, W, C) uint16."""
    import struct
    import zlib

    data = path.read_bytes()
    pos, idat, head = 8, b"", None
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos : pos + 8])
        body = data[pos + 8 : pos + 8 + n]
        head = body if kind == b"IHDR" else head
        idat += body if kind == b"IDAT" else b""
        pos += 12 + n
    w, h, depth, colour = struct.unpack(">IIBB", head[:10])
    assert depth == 16
    c = {2: 3, 6: 4}[colour]
    bpp, stride = 2 * c, 2 * c * w
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, stride + 1)
    out = np.zeros((h, stride), np.int64)
    for y in range(h):
        f, line = raw[y, 0], raw[y, 1:].astype(np.int64)
        prev = out[y - 1] if y else np.zeros(stride, np.int64)
        for x in range(stride):
            a = out[y, x - bpp] if x >= bpp else 0
            b, cc = prev[x], prev[x - bpp] if x >= bpp else 0
            pred = {0: 0, 1: a, 2: b, 3: (a + b) // 2}.get(int(f))
            if pred is None:  # Paeth
                p = a + b - cc
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - cc)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else cc)
            out[y, x] = (line[x] + pred) & 0xFF
    return out.astype(np.uint8).reshape(h, w, bpp).view(">u2").reshape(h, w, c).astype(np.uint16)


@pytest.mark.slow
def test_outputs_people_use_jpeg_tiff_and_16_bit_png_into_folders_made_for_them(tmp_path):
    """-o x.jpg (--jpeg-quality), x.tif (32-bit float, the .npy's values), x.png with
    --png-bits 16 (the 8-bit PNG's tone map and encoding, 256 times finer), each into a
    folder that did not exist (made); a render that fails leaves no folder behind."""
    size = ("--size", "96x72", "--samples", "1", "--env", "sky-hdr")
    outs = {
        "png": tmp_path / "a" / "x.png",
        "jpg": tmp_path / "b" / "c" / "x.jpg",
        "small": tmp_path / "x-small.jpg",
        "tif": tmp_path / "d" / "x.tif",
        "npy": tmp_path / "x.npy",
        "png16": tmp_path / "e" / "x16.png",
    }
    extra = {"small": ("--jpeg-quality", "20"), "png16": ("--png-bits", "16")}
    for key, out in outs.items():
        res = run_vkenv("render", *size, *extra.get(key, ()), "-o", out)
        assert res.returncode == 0, res.stderr
    png = np.asarray(Image.open(outs["png"]))[..., :3].astype(int)
    jpg = np.asarray(Image.open(outs["jpg"])).astype(int)
    assert jpg.shape == png.shape and np.abs(jpg - png).mean() < 3  # lossy, close
    assert outs["small"].stat().st_size < outs["jpg"].stat().st_size
    import tifffile

    tif = tifffile.imread(outs["tif"])
    assert tif.dtype == np.float32
    np.testing.assert_array_equal(tif, np.load(outs["npy"])[..., : tif.shape[-1]])
    deep = _png16(outs["png16"])[..., :3].astype(np.int64)
    np.testing.assert_array_equal(np.asarray(Image.open(outs["png16"]))[..., :3], deep >> 8)
    # 8 bits from the shader, 16 from the host: one 8-bit step apart at most, bar MSAA-free
    # rounding at the sky's brightest texels
    step = np.abs(deep / 257.0 - png)
    assert np.percentile(step, 99.9) <= 1.0 and len(np.unique(deep)) > 4 * len(np.unique(png))
    failed = tmp_path / "f" / "g" / "x.png"
    res = run_vkenv("render", "--env", "nosuchsky", "-o", failed)
    assert res.returncode == 1 and not (tmp_path / "f").exists()
    res = run_vkenv("render", "--png-bits", "16", "-o", tmp_path / "h" / "x.jpg")
    assert res.returncode == 1 and "--png-bits 16" in res.stderr
    assert not (tmp_path / "h").exists()


def test_fish_completion_names_every_command_flag_and_choice():
    """`vkenv completion fish`: a line a subcommand and a line a flag, the values of choice
    flags, each line's quotes balanced (fish would reject the file otherwise)."""
    import re

    from vkenv.cli import _parser, completion_script

    script = completion_script(_parser(), "fish")
    lines = script.splitlines()
    assert all(line.startswith("complete -c vkenv ") for line in lines)
    for line in lines:
        assert line.replace("\\'", "").count("'") % 2 == 0, line
    for command in ("render", "batch", "compare-gl", "accuracy", "plan", "bake", "devices"):
        assert f"-a {command} -d" in script
    render = [ln for ln in lines if "__fish_seen_subcommand_from render'" in ln]
    assert any("-l size " in ln for ln in render) and any("-s o " in ln for ln in render)
    tonemap = next(ln for ln in render if "-l tonemap " in ln)
    assert re.search(r"-xa '[^']*aces[^']*'", tonemap)


def test_a_value_starting_with_a_minus_is_the_flags_value():
    """`--env-rotation -90,0,0` (docs/conventions.md's Blender recipe) was refused as an
    unknown flag: argparse takes only plain negative numbers as values."""
    from vkenv.cli.parser import negative_values

    assert negative_values(["render", "--env-rotation", "-90,0,0", "-o", "-1.png"]) == [
        "render", "--env-rotation=-90,0,0", "-o-1.png"]  # fmt: skip
    assert negative_values(["--kr", "-.5", "--size=1x1", "-3"]) == ["--kr=-.5", "--size=1x1", "-3"]
    assert negative_values(["render", "-q", "--env", "sky"]) == ["render", "-q", "--env", "sky"]


@pytest.mark.slow
@pytest.mark.vulkan
def test_a_negative_rotation_renders_as_its_equals_form(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    common = ["--size", "32x24", "--samples", "1"]
    assert vkenv("render", "--env-rotation", "-90,0,0", *common, "-o", a).returncode == 0
    assert vkenv("render", "--env-rotation=-90,0,0", *common, "-o", b).returncode == 0
    assert a.read_bytes() == b.read_bytes()
    c = tmp_path / "c.png"
    assert vkenv("render", "--env-rotation", "90,0,0", *common, "-o", c).returncode == 0
    assert a.read_bytes() != c.read_bytes()
