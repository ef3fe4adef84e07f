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
    from vkenv import batch
    from vkenv.errors import SceneError

    made = []
    monkeypatch.setattr(batch, "_orbit_camera", lambda *a: made.append(a))
    sweep = {"cameras": {"orbit": 1_000_000, "elevations": [0.0] * 1000}}
    with pytest.raises(SceneError, match="1000000000 cameras"):
        batch.sweep_from_dict(sweep)
    assert not made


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
