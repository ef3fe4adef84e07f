"""Frames in flight (`vkenv.frames.FrameWriter`) and how output sets reach the disk
(`OutputSet` durability): every frame lands, in order and intact, or none does; a worker's
error reaches the caller; the set is flushed once, not once a file."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from helpers import run_vkenv
from PIL import Image

from vkenv import images
from vkenv.frames import FrameWriter
from vkenv.images import OutputSet, output


def _frames(n: int, h: int = 24, w: int = 32) -> list[np.ndarray]:
    rng = np.random.default_rng(3)
    return [rng.integers(0, 256, (h, w, 4), dtype=np.uint8) for _ in range(n)]


def test_every_frame_lands_intact_and_only_at_commit(tmp_path):
    frames = _frames(12)
    with OutputSet() as out:
        with FrameWriter(out, workers=3, depth=2) as writer:
            for i, f in enumerate(frames):
                writer.put(tmp_path / f"f_{i:02d}.png", f)
        assert not list(tmp_path.glob("f_*.png"))  # written, not yet in place
    assert writer.written == [tmp_path / f"f_{i:02d}.png" for i in range(12)]
    for i, f in enumerate(frames):
        assert np.array_equal(np.asarray(Image.open(tmp_path / f"f_{i:02d}.png")), f)
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"f_{i:02d}.png" for i in range(12)]


def test_a_failing_frame_reaches_the_caller_and_leaves_nothing(tmp_path):
    frames = _frames(6)
    frames[3] = frames[3].astype(np.float32)  # write_png refuses it, in a worker
    with (
        pytest.raises(ValueError, match="write_png wants"),
        OutputSet() as out,
        FrameWriter(out, workers=2) as writer,
    ):
        for i, f in enumerate(frames):
            writer.put(tmp_path / f"f_{i}.png", f)
            if i == 3:
                writer._futures[-1].exception()  # let it fail before the next put
    assert not list(tmp_path.iterdir())  # no frame, no temporary file


def test_no_more_than_depth_frames_wait(tmp_path, monkeypatch):
    """put blocks while ``depth`` frames are queued: memory stays bounded."""
    gate, waiting, most = threading.Event(), [0], [0]
    lock = threading.Lock()
    real = images.write_image

    def slow(*a, **k):
        with lock:
            waiting[0] += 1
            most[0] = max(most[0], waiting[0])
        gate.wait(5)
        with lock:
            waiting[0] -= 1
        return real(*a, **k)

    monkeypatch.setattr("vkenv.frames.write_image", slow)
    with OutputSet() as out, FrameWriter(out, workers=2, depth=3) as writer:
        t = threading.Thread(
            target=lambda: [
                writer.put(tmp_path / f"f_{i}.png", f) for i, f in enumerate(_frames(8))
            ]
        )
        t.start()
        t.join(0.5)
        assert t.is_alive()  # blocked on the fourth frame
        assert len(writer._futures) == 3
        gate.set()
        t.join(10)
    assert most[0] <= 2 and len(list(tmp_path.glob("f_*.png"))) == 8


@pytest.mark.parametrize(
    "durability, syncs, fsyncs", [("set", 1, 0), ("file", 0, 5), ("none", 0, 0)]
)
def test_a_set_is_flushed_once_a_file_system_not_once_a_file(tmp_path, monkeypatch, durability,
                                                              syncs, fsyncs):  # fmt: skip
    calls = {"syncfs": 0, "fsync": 0}
    real_syncfs, real_fsync = output._syncfs, output._fsync_path

    def count_syncfs(folder):
        calls["syncfs"] += 1
        return real_syncfs(folder)

    def count_fsync(path):
        calls["fsync"] += 1
        return real_fsync(path)

    monkeypatch.setattr(output, "_syncfs", count_syncfs)
    monkeypatch.setattr(output, "_fsync_path", count_fsync)
    with OutputSet(durability) as out:
        for i, f in enumerate(_frames(5)):
            images.write_png(tmp_path / f"f_{i}.png", f, out)
    assert (calls["syncfs"], calls["fsync"]) == (syncs, fsyncs)
    assert len(list(tmp_path.glob("f_*.png"))) == 5


def test_without_syncfs_a_set_flushes_each_file(tmp_path, monkeypatch):
    done = []
    monkeypatch.setattr(output, "_syncfs", lambda folder: False)
    monkeypatch.setattr(output, "_fsync_path", lambda p: done.append(p))
    with OutputSet() as out:
        for i, f in enumerate(_frames(3)):
            images.write_png(tmp_path / f"f_{i}.png", f, out)
    assert len(done) == 3


def test_a_bad_durability_is_refused():
    with pytest.raises(ValueError, match="durability"):
        OutputSet("sometimes")


@pytest.mark.slow
@pytest.mark.vulkan
def test_turntable_png_level_changes_the_size_not_the_pixels(tmp_path):
    sizes = {}
    for level in (0, 9):
        out = tmp_path / str(level) / "t.png"
        res = run_vkenv("render", "--turntable", "3", "--png-level", str(level), "--size",
                        "64x48", "--samples", "1", "-q", "-o", out)  # fmt: skip
        assert res.returncode == 0, res.stderr
        sizes[level] = sum(p.stat().st_size for p in out.parent.glob("t_*.png"))
    for i in range(3):
        a = np.asarray(Image.open(tmp_path / "0" / f"t_{i:04d}.png"))
        b = np.asarray(Image.open(tmp_path / "9" / f"t_{i:04d}.png"))
        assert np.array_equal(a, b)
    assert sizes[9] < sizes[0] / 2


def test_png_level_out_of_range_is_refused(tmp_path):
    res = run_vkenv("render", "--png-level", "12", "-o", tmp_path / "x.png")
    assert res.returncode != 0 and "--png-level" in res.stderr
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("level", [0, 1, 6, 9])
def test_vkenvs_png_encoder_round_trips_through_pillow(level):
    """encode_png (Sub filter, zlib) against Pillow's decoder: noise and gradients, RGB and
    RGBA, a 1x1 picture, odd sizes; alpha all 255 is dropped."""
    import io

    from vkenv.images import encode_png

    rng = np.random.default_rng(level)
    shapes = ((1, 1, 3), (1, 1, 4), (7, 5, 3), (33, 17, 4), (480, 640, 3))
    cases = [rng.integers(0, 256, s, dtype=np.uint8) for s in shapes]
    ramp = np.broadcast_to(np.arange(256, dtype=np.uint8)[None, :, None], (16, 256, 4)).copy()
    cases.append(ramp)  # alpha 0..255 along a row
    for a in cases:
        back = np.asarray(Image.open(io.BytesIO(encode_png(a, level))))
        assert np.array_equal(back, a), a.shape
    opaque = rng.integers(0, 256, (9, 11, 4), dtype=np.uint8)
    opaque[..., 3] = 255
    back = np.asarray(Image.open(io.BytesIO(encode_png(opaque, level))))
    assert back.shape == (9, 11, 3) and np.array_equal(back, opaque[..., :3])


def test_a_signal_while_the_set_is_flushed_leaves_nothing(tmp_path, monkeypatch):
    """Ctrl-C or SIGTERM (raised as an exception) during the one flush of the set: no file
    lands and no temporary file stays (a batch run caught this: it left .part files)."""

    def interrupted(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(OutputSet, "_flush", interrupted)
    with pytest.raises(KeyboardInterrupt), OutputSet() as out:
        for i, f in enumerate(_frames(3)):
            images.write_png(tmp_path / f"f_{i}.png", f, out)
    assert not list(tmp_path.iterdir())
