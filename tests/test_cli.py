"""The command line, run as a user runs it: a subprocess, its exit code and its output."""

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
        (["-o", "{tmp}/none/x.png"], "does not exist"),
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
