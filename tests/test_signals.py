"""Signals against a real subprocess: SIGINT and SIGTERM end the work promptly, exit
130 / 143, and leave nothing behind (no temporary file, no partial set of numbered
frames, an existing output untouched). The response times these tests allow are loose
(a loaded CI machine); benchmarks/bench_signals.py prints the measured ones."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest
from helpers import Terminal

SIGNALS = [signal.SIGINT, signal.SIGTERM]
PROMPT = 5.0  # seconds; measured 0.1-0.2 s on lavapipe (2 cores)


def _start(*args, cwd):
    env = dict(os.environ, VKENV_VALIDATION="0")  # the layer would only slow the work
    return subprocess.Popen(
        [sys.executable, "-m", "vkenv.cli", *map(str, args)],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _stop(p, sig, said=None):
    """Signal ``p``; (seconds until it ended, its stderr); ``said``: its `helpers.Terminal`."""
    assert p.poll() is None, "the work ended before the signal: make it longer"
    t0 = time.monotonic()
    p.send_signal(sig)
    if said is None:
        _, err = p.communicate(timeout=60)
        return time.monotonic() - t0, err
    p.wait(timeout=60)
    took = time.monotonic() - t0
    return took, said.close()


def _start_on_terminal(*args, cwd):
    """`_start` with stderr a terminal: (the process, its `helpers.Terminal`), bars at once."""
    said = Terminal()
    env = dict(os.environ, VKENV_VALIDATION="0", VKENV_PROGRESS_DELAY="0")
    p = subprocess.Popen(
        [sys.executable, "-m", "vkenv.cli", *map(str, args)],
        cwd=cwd,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=said.slave,
    )
    said.start()
    return p, said


@pytest.mark.vulkan
@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_numbered_frames_all_or_none(tmp_path, sig):
    frames = tmp_path / "frames"
    p = _start(
        "render", "--turntable", "400", "--size", "32x24", "-o", frames / "f.png", cwd=tmp_path
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # until some frames are written (as temporaries)
        if frames.is_dir() and len(os.listdir(frames)) >= 5:
            break
        time.sleep(0.05)
    took, err = _stop(p, sig)
    assert p.returncode == 128 + sig, err
    assert f"interrupted ({sig.name})" in err and "Traceback" not in err, err
    assert took < PROMPT, f"{took:.2f} s to stop"
    assert not frames.exists() or not os.listdir(frames), os.listdir(frames)


@pytest.mark.slow
@pytest.mark.vulkan
@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_a_long_prefilter_stops_within_one_submission(tmp_path, sig):
    """65536 samples a texel over a 256² cube: tens of seconds of GPU work, which used to
    be one submission a level (37.8 s before Ctrl-C was seen). `--everything`: the plan
    would cut a 32x24 picture's cube to 64² and two levels, done in under 3 s on a quick
    machine, before the signal."""
    (tmp_path / "p.png").write_bytes(b"old")
    p = _start(
        "render", "--material", "prefiltered", "--roughness", "0.05",
        "--prefilter-samples", "65536", "--env-size", "256", "--size", "32x24",
        "--everything", "-o", "p.png", cwd=tmp_path,
    )  # fmt: skip
    time.sleep(4)  # past start-up and the sky's bake, into the prefilter
    took, err = _stop(p, sig)
    assert p.returncode == 128 + sig, err
    assert took < PROMPT, f"{took:.2f} s to stop"
    assert sorted(os.listdir(tmp_path)) == ["p.png"]
    assert (tmp_path / "p.png").read_bytes() == b"old"


@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_a_signal_in_the_middle_of_a_write_leaves_no_temporary_file(tmp_path, sig):
    """The signal arrives while an output is half written (as in a PNG or GIF encode):
    the temporary file goes, the old output stays as it was."""
    target = tmp_path / "out.png"
    target.write_bytes(b"old picture")
    code = textwrap.dedent(f"""
        import os, signal, sys, time
        from vkenv.errors import Interrupted
        from vkenv.images import atomic_write
        from vkenv.signals import handled

        def write(p):
            with open(p, "wb") as f:
                f.write(b"half a pict")
                f.flush()
                os.kill(os.getpid(), {int(sig)})
                time.sleep(5)
                f.write(b"ure")

        try:
            with handled():
                atomic_write({str(target)!r}, write)
        except Interrupted as exc:
            sys.exit(128 + exc.signum)
    """)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 128 + sig, res.stderr
    assert os.listdir(tmp_path) == ["out.png"]
    assert target.read_bytes() == b"old picture"


@pytest.mark.slow
@pytest.mark.vulkan
def test_a_heavy_frame_stops_within_one_band(tmp_path):
    """One mc frame with 4096 samples a pixel takes over a minute here; drawn in bands of
    rows (one bounded submission each) it answers Ctrl-C within one (measured 0.6 s)."""
    p = _start(
        "render", "--material", "mc", "--mc-samples", "4096", "--roughness", "0.3",
        "-o", "mc.png", cwd=tmp_path,
    )  # fmt: skip
    time.sleep(4)
    took, err = _stop(p, signal.SIGINT)
    assert p.returncode == 130, err
    assert took < PROMPT, f"{took:.2f} s to stop"
    assert os.listdir(tmp_path) == []


@pytest.mark.slow
@pytest.mark.vulkan
@pytest.mark.parametrize(
    "args",
    [
        ("--trace-samples", "1024", "--bounces", "1", "--size", "160x120"),
        ("--trace-samples", "64", "--accumulate", "4096", "--bounces", "1", "--size", "320x240"),
        ("--bounces", "16", "--size", "1920x1080"),
    ],
    ids=["many-paths", "many-passes", "many-bounces"],
)
def test_a_long_traced_frame_stops_within_one_submission(tmp_path, args):
    """Traced frames answered Ctrl-C only once their one submission ended: 1024 paths a
    pixel at 160x120 after 17-19 s, 16 bounces at 4k after 3.5-10.75 s. Now a picture's
    paths are drawn in chunks and what one path cannot fit in bands (measured 0.06-0.9 s;
    the bound leaves room for a second worker on the machine: 2 s was passed once, by a
    4k frame of 16 bounces under both workers' load; one whole submission before the
    chunks was 3.5 s at the least).

    The signal comes once the first pass is done (its progress bar, on a terminal), not
    at a fixed time: llvmpipe compiles a traced program at its first dispatch, 4-6 s on
    an empty shader cache (as CI's is) and longer under load, inside that submission,
    where nothing can cut it short (a fixed 5 s landed in it: 3.1 s to stop)."""
    p, said = _start_on_terminal(
        "render", "--reflections", "traced", *args, "-o", "t.png", cwd=tmp_path
    )
    try:
        said.wait_for(r"\| *[1-9][0-9.]*[kM]?/", timeout=120)  # a pass done: compiled
    except BaseException:
        p.kill()  # not left running, for the tests after this one
        p.wait()
        raise
    time.sleep(0.5)
    took, err = _stop(p, signal.SIGINT, said)
    assert p.returncode == 130, err
    assert took < 3.0, f"{took:.2f} s to stop"
    assert os.listdir(tmp_path) == []


def test_a_deferred_signal_comes_once_when_the_block_ends():
    """Inside `deferred` a signal is noted, not raised; as the block ends it goes to the
    handler that was there (ours, or Python's own KeyboardInterrupt), once."""
    from vkenv.errors import Interrupted
    from vkenv.signals import deferred, handled

    got = []
    with pytest.raises(Interrupted), handled():
        with deferred():
            signal.raise_signal(signal.SIGTERM)
            signal.raise_signal(signal.SIGTERM)
            got.append("after the signals")
        got.append("never")
    assert got == ["after the signals"]
    # Python's own handler, as an interactive process has it (a background job of a
    # non-interactive shell starts with SIGINT ignored, and Python then installs none)
    started_with = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt), deferred():
            signal.raise_signal(signal.SIGINT)
            got.append("held")
        assert got[-1] == "held"
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, started_with)


# pathlib's write_bytes, interrupted between its open and its with, leaves the file object
# to the garbage collector (CPython's, not ours: the file itself is removed)
@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::ResourceWarning")
def test_signals_at_random_moments_never_leave_a_temporary_file(tmp_path):
    """Ctrl-C at 300 random moments while sets of two files are written over and over:
    never a temporary file left. Blocking the signals round the renames and the making
    of a temporary file left one in 18 of 400 tries (Python runs a handler some bytecodes
    after the signal came, by then inside the block); a batch interrupted in CI kept one."""
    import random

    from vkenv.errors import Interrupted
    from vkenv.images import OutputSet
    from vkenv.signals import handled

    data, rng, left = os.urandom(20000), random.Random(7), []
    for _ in range(300):
        timer = threading.Timer(rng.uniform(0.001, 0.006), os.kill, (os.getpid(), signal.SIGINT))
        try:
            with handled():
                try:
                    timer.start()
                    for i in range(100000):
                        with OutputSet("none") as out:
                            out.write(tmp_path / f"f{i % 5}.png", lambda p: p.write_bytes(data))
                            out.write(tmp_path / f"f{i % 5}.exr", lambda p: p.write_bytes(data))
                except Interrupted:
                    pass
        finally:
            timer.join()
        left += [n for n in os.listdir(tmp_path) if ".part" in n]
    assert not left, left


@pytest.mark.parametrize("at", range(6))
def test_handlers_come_back_even_when_a_signal_lands_mid_swap(monkeypatch, at):
    """A handler runs some bytecodes after its signal came, so it may raise while the
    handlers are being swapped in or put back: the `at`-th change of a handler (of the
    three swapped in, then the three put back) raises here, and every handler is still
    the one it was before the block (one swapped in and never put back would swallow
    every later Ctrl-C)."""
    from vkenv import signals

    before = {s: signal.getsignal(s) for s in signals.SIGNALS}
    real, calls = signal.signal, [0]

    def flaky(s, h):
        calls[0] += 1
        result = real(s, h)
        if calls[0] == at + 1:
            raise KeyboardInterrupt  # as a pending SIGINT's handler would
        return result

    monkeypatch.setattr(signal, "signal", flaky)
    for block in (signals.deferred, signals.handled):
        calls[0] = 0
        with pytest.raises(KeyboardInterrupt), block():
            pass
        assert {s: signal.getsignal(s) for s in signals.SIGNALS} == before, block.__name__


def test_a_signal_whose_handler_runs_inside_a_finaliser_is_not_lost():
    """A SIGTERM whose handler ran inside a weakref callback or a __del__ (where Python
    prints "Exception ignored" and goes on) was lost: a batch exited 0 instead of 143. The
    swallowed Interrupted reaches sys.unraisablehook, which sends the signal again: it
    lands in the ordinary code that follows."""
    import signal

    from vkenv.errors import Interrupted
    from vkenv.signals import handled

    class Dies:
        def __del__(self):
            signal.raise_signal(signal.SIGTERM)
            total = 0
            for i in range(10_000):  # the handler runs here, inside the finaliser
                total += i

    reached = []
    with pytest.raises(Interrupted) as e, handled():
        Dies()  # its finaliser runs at once
        until = time.monotonic() + 2.0
        while time.monotonic() < until:  # the signal sent again lands here
            pass
        reached.append(until)
    assert e.value.signum == signal.SIGTERM and not reached
