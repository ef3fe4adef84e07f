"""`vkenv batch`: a sweep rendered into a dataset folder, on the local pool and on a local
Ray head: every frame the same pixels as a direct render, the manifest's cameras true to
the pictures (a ray through a pixel meets the sphere at the depth the AOV says),
resumable, and refusing what it cannot do with one line naming the file or field."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT, run_vkenv
from PIL import Image

from vkenv import Renderer, SceneError
from vkenv.batch import load_sweep

pytestmark = pytest.mark.vulkan

SCENE = """
[camera]
eye = [0.3, 0.5, 3.0]
target = [0.0, 0.0, 0.0]
fov_y = 45
[environment]
source = "sky"
size = 32
[render]
width = 80
height = 60
samples = 1
[[objects]]
shape = "sphere"
"""


def sweep_file(folder: Path, body: str) -> Path:
    (folder / "scene.toml").write_text(SCENE)
    path = folder / "sweep.toml"
    path.write_text('scene = "scene.toml"\n' + body)
    return path


SWEEP = """aovs = ["depth"]
objects = ["sphere", "cube"]
[cameras]
orbit = 3
elevations = [0.0, 35.0]
[[materials]]
model = "mirror"
kr = "gold"
"""


def pixels(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGBA"))


def frame_pictures(out: Path) -> list[Path]:
    """The frames' pictures in ``out`` and its variants' folders (not depth or masks)."""
    found = out.rglob("frame_*.png") if out.is_dir() else []
    return sorted(p for p in found if p.suffixes[-2:-1] not in ([".depth"], [".mask"]))


def files_in(out: Path) -> dict[str, bytes]:
    """Every file under ``out``, by its path relative to it."""
    return {str(p.relative_to(out)): p.read_bytes() for p in out.rglob("*") if p.is_file()}


def manifest_frames(out: Path) -> int:
    """The frames the manifests under ``out`` list."""
    return sum(len(json.loads(m.read_text())["frames"]) for m in out.rglob("transforms.json"))


@pytest.mark.slow
def test_a_sweep_renders_every_frame_as_a_direct_render_would(tmp_path):
    sweep_path = sweep_file(tmp_path, SWEEP)
    out = tmp_path / "out"
    res = run_vkenv("batch", sweep_path, "-o", out, "--workers", "2", "--chunk", "2")
    assert res.returncode == 0, res.stderr
    assert "rendered 12 frames locally, skipped 0" in res.stdout
    assert "wrote 2 manifests, one a variant" in res.stdout
    sweep = load_sweep(sweep_path)
    names = sorted(files_in(out))
    # a variant a folder (sphere, cube), each with its manifest; the index beside them
    want = [f"variant_{i // 6:03d}/frame_{i:05d}.{x}" for i in range(12) for x in ("png", "exr")]
    want += [f"variant_00{v}/transforms.json" for v in (0, 1)]
    assert names == sorted([*want, ".vkenv-batch.json", "variants.json"])
    index = json.loads((out / "variants.json").read_text())["variants"]
    assert [(v["folder"], v["shape"], v["frames"]) for v in index] == [
        ("variant_000", "sphere", 6), ("variant_001", "cube", 6)]  # fmt: skip
    for f in (sweep.frames[0], sweep.frames[4], sweep.frames[11]):  # both shapes, elevations
        with Renderer(sweep.scenes[f.variant]) as r:
            direct = r.render(f.camera)
        assert np.array_equal(pixels(out / sweep.files(f)[0]), direct), f.name


def test_the_manifest_cameras_meet_the_sphere_where_the_depth_aov_says(tmp_path):
    """NeRF's convention end to end: a ray through pixel (u, v) of frame k, from the
    manifest's intrinsics and camera-to-world matrix, meets the unit sphere at the view
    depth the frame's EXR holds there."""
    import OpenEXR

    out = tmp_path / "out"
    res = run_vkenv("batch", sweep_file(tmp_path, SWEEP), "-o", out, "--workers", "1")
    assert res.returncode == 0, res.stderr
    m = json.loads((out / "variant_000" / "transforms.json").read_text())  # the sphere's
    assert (m["w"], m["h"]) == (80, 60) and m["fl_x"] == m["fl_y"]
    assert m["camera_angle_y"] == pytest.approx(np.radians(45))
    assert m["variant"]["shape"] == "sphere" and len(m["frames"]) == 6
    checked = 0
    for frame in m["frames"]:
        with OpenEXR.File(str(out / "variant_000" / frame["aov_path"])) as f:
            depth = f.channels()["depth"].pixels
        c2w = np.array(frame["transform_matrix"])
        for v, u in ((30, 40), (22, 33), (37, 47), (26, 45)):
            d_cam = np.array(
                [(u + 0.5 - m["cx"]) / m["fl_x"], -(v + 0.5 - m["cy"]) / m["fl_y"], -1]
            )
            o, d = c2w[:3, 3], c2w[:3, :3] @ d_cam
            # |o + t d| = 1: the nearer root; depth is along the view axis (-z), t·1
            a, b, c = d @ d, 2 * o @ d, o @ o - 1
            t = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
            assert depth[v, u] == pytest.approx(t, rel=2e-3), (frame["file_path"], u, v)
            checked += 1
    assert checked == 24


@pytest.mark.slow
def test_a_second_run_renders_only_what_is_missing(tmp_path):
    sweep_path = sweep_file(tmp_path, SWEEP)
    out = tmp_path / "out"
    assert run_vkenv("batch", sweep_path, "-o", out, "--workers", "1").returncode == 0
    before = files_in(out)
    for n in ("variant_000/frame_00003.png", "variant_001/frame_00007.exr", "variants.json",
              "variant_000/transforms.json"):  # fmt: skip
        (out / n).unlink()
    (out / "variant_001" / ".frame_00009.png.abc.part.png").write_bytes(b"half")  # a kill's
    res = run_vkenv("batch", sweep_path, "-o", out, "--workers", "1")
    assert res.returncode == 0, res.stderr
    assert "rendered 2 frames locally, skipped 10" in res.stdout
    assert files_in(out) == before  # the same bytes, and the temporary file gone


@pytest.mark.slow
def test_a_folder_of_another_sweep_is_refused(tmp_path):
    out = tmp_path / "out"
    assert run_vkenv("batch", sweep_file(tmp_path, SWEEP), "-o", out, "-q").returncode == 0
    other = sweep_file(tmp_path, SWEEP.replace("orbit = 3", "orbit = 4"))
    res = run_vkenv("batch", other, "-o", out)
    assert res.returncode == 1
    assert f"{out}: holds the frames of another sweep" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "body, message",
    [
        ("[cameras]\norbit = 0\n", "cameras.orbit: must be an integer in [1, 1000000]"),
        ("[cameras]\nelevations = [95]\n", "cameras.elevations.0: must be a number of degrees"),
        ("[cameras]\norbit = 2\nlist = [{eye = [0, 0, 3]}]\n", "cameras.list: give a list"),
        ('objects = ["teapot"]\n', "objects.0: unknown shape 'teapot'"),
        ('aovs = ["albedo"]\n', "aovs.0: unknown AOV 'albedo'"),
        ("frames = 3\n", "unknown key 'frames'"),
        ('[[environments]]\nsource = "sky"\nsize = 0\n', "environments[0].size"),
        ('[[materials]]\nmodel = "glass"\n', "materials[0].model"),
    ],
)
def test_a_bad_sweep_is_one_line_naming_the_field(tmp_path, body, message):
    out = tmp_path / "out"
    res = run_vkenv("batch", sweep_file(tmp_path, body), "-o", out)
    assert res.returncode == 1, res.stdout
    assert message in res.stderr and "sweep.toml" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize("signum, workers", [(signal.SIGINT, 2), (signal.SIGTERM, 1)])
def test_an_interrupted_batch_leaves_whole_frames_and_resumes(tmp_path, signum, workers):
    """A signal part way (the pool's processes, or one worker in the command itself):
    exit 128 + signal, every frame there is whole (decodes) with all its files, no
    temporary file, no manifest; the next run renders the rest."""
    sweep_path = sweep_file(tmp_path, SWEEP.replace("orbit = 3", "orbit = 20"))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "vkenv.cli", "batch", str(sweep_path), "-o", str(out),
           "--workers", str(workers), "--chunk", "1"]  # fmt: skip
    env = {**os.environ, "VKENV_VALIDATION": "0"}
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=ROOT)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(frame_pictures(out)) < 5:
        time.sleep(0.05)
    p.send_signal(signum)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 128 + signum, err
    pngs = frame_pictures(out)
    assert 5 <= len(pngs) < 80
    for png in pngs:
        assert pixels(png).shape == (60, 80, 4)
        assert png.with_suffix(".exr").is_file()  # a frame's files together
    assert not [n for n in files_in(out) if ".part" in n]
    assert manifest_frames(out) == 0
    res = run_vkenv("batch", sweep_path, "-o", out, "--workers", "1")
    assert res.returncode == 0, res.stderr
    assert f"skipped {len(pngs)}" in res.stdout
    assert manifest_frames(out) == 80


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("ray", path=str(Path(sys.executable).parent)) is None,
                    reason="needs Ray (the cluster extra)")  # fmt: skip
def test_a_sweep_sharded_over_a_local_ray_head_gives_the_same_dataset(tmp_path):
    import tempfile

    ray = str(Path(sys.executable).parent / "ray")
    port = _free_port()
    ray_tmp = tempfile.mkdtemp(prefix="vkr-")  # short: its sockets' paths are limited
    import secrets

    # Ray's token authentication: the head and every client share the token
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "token",
           "RAY_AUTH_TOKEN": secrets.token_hex(16)}  # fmt: skip
    start = [ray, "start", "--head", f"--port={port}", "--num-cpus=2",
             "--include-dashboard=false", "--disable-usage-stats",
             f"--temp-dir={ray_tmp}", "--object-store-memory=200000000"]  # fmt: skip
    up = subprocess.run(start, capture_output=True, text=True, env=env, timeout=180)
    assert up.returncode == 0, up.stdout + up.stderr
    try:
        sweep_path = sweep_file(tmp_path, SWEEP)
        res = run_vkenv(
            "batch", sweep_path, "-o", tmp_path / "ray-out", "--ray", f"127.0.0.1:{port}",
            env=env,
        )  # fmt: skip
        assert res.returncode == 0, res.stderr
        assert "rendered 12 frames on Ray" in res.stdout
    finally:
        subprocess.run([ray, "stop", "--force"], capture_output=True, env=env, timeout=120)
        shutil.rmtree(ray_tmp, ignore_errors=True)
    res = run_vkenv("batch", sweep_path, "-o", tmp_path / "local-out", "--workers", "1")
    assert res.returncode == 0, res.stderr
    local, remote = files_in(tmp_path / "local-out"), files_in(tmp_path / "ray-out")
    assert sorted(local) == sorted(remote)
    for name in sorted(local):
        a, b = tmp_path / "local-out" / name, tmp_path / "ray-out" / name
        if name.endswith(".png"):
            assert np.array_equal(pixels(a), pixels(b)), name
        elif name.endswith("s.json"):  # the manifests and the index
            assert a.read_text() == b.read_text()


def test_load_sweep_names_a_missing_file(tmp_path):
    with pytest.raises(SceneError, match="no such sweep file"):
        load_sweep(tmp_path / "nope.toml")


@pytest.mark.parametrize(
    "address, message",
    [
        ("127.0.0.1:9", "nothing answers there"),
        ("nowhere", "not an address"),
        ("127.0.0.1:\u00b2", "not an address"),  # a digit to str.isdigit, not to int()
        ("127.0.0.1:99999", "not an address"),
    ],
)
def test_a_ray_address_where_nothing_answers_is_one_line_at_once(tmp_path, address, message):
    """Ray itself retries an address for minutes; the batch checks it first, and makes no
    folder."""
    out = tmp_path / "out"
    t0 = time.monotonic()
    res = run_vkenv("batch", sweep_file(tmp_path, SWEEP), "-o", out, "--ray", address)
    assert res.returncode == 1 and f"--ray {address}: {message}" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not out.exists()
    assert time.monotonic() - t0 < 30


def _workers_of(pid: int) -> list[int]:
    """The pool's worker processes under ``pid`` (spawned: their command line says so;
    multiprocessing's resource tracker is not one)."""
    kids = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        kids += [int(k) for k in (task / "children").read_text().split()]
    out = []
    for k in kids:
        try:
            cmd = Path(f"/proc/{k}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmd and b"resource_tracker" not in cmd:
            out.append(k)
    return out


@pytest.mark.slow
def test_a_batch_whose_worker_dies_stops_with_one_line_and_resumes(tmp_path):
    """A worker killed part way (as the OOM killer does): the batch hung for ever waiting
    for it. Now one line naming the worker and its signal, exit 1, whole frames only; the
    next run renders the rest."""
    sweep_path = sweep_file(tmp_path, SWEEP.replace("orbit = 3", "orbit = 20"))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "vkenv.cli", "batch", str(sweep_path), "-o", str(out),
           "--workers", "2", "--chunk", "1"]  # fmt: skip
    env = {**os.environ, "VKENV_VALIDATION": "0"}
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=ROOT)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(frame_pictures(out)) < 3:
            time.sleep(0.05)
        workers = _workers_of(p.pid)
        assert len(workers) == 2, workers
        os.kill(workers[0], signal.SIGKILL)
        _, err = p.communicate(timeout=60)
    finally:  # a batch that hangs is ended, and its workers (they hold its pipes open)
        if p.poll() is None:
            for w in _workers_of(p.pid):
                os.kill(w, signal.SIGKILL)
            p.kill()
            p.communicate()
    lines = err.decode().strip().splitlines()
    assert p.returncode == 1 and len(lines) == 1, err
    assert f"worker process {workers[0]} died (SIGKILL)" in lines[0], lines
    for png in frame_pictures(out):
        assert pixels(png).shape == (60, 80, 4)
    assert not [n for n in files_in(out) if ".part" in n]
    res = run_vkenv("batch", sweep_path, "-o", out, "--workers", "1")
    assert res.returncode == 0, res.stderr
    assert manifest_frames(out) == 80


def test_a_changed_input_file_makes_another_sweep(tmp_path):
    """A resumed batch whose environment file changed between runs mixed old and new
    frames silently: the sweep's digest now holds what its files hold."""
    from vkenv.batch import claim

    env = tmp_path / "env.png"
    Image.new("RGB", (64, 32), (40, 80, 160)).save(env)
    path = sweep_file(tmp_path, '[[environments]]\nsource = "env.png"\n')
    first = load_sweep(path)
    assert load_sweep(path).digest == first.digest  # the same files, the same sweep
    out = tmp_path / "out"
    claim(first, out)
    (out / "frame_00000.png").write_bytes(b"a frame of the first run")
    Image.new("RGB", (64, 32), (160, 80, 40)).save(env)  # the sky changed
    second = load_sweep(path)
    assert second.digest != first.digest
    with pytest.raises(SceneError, match="before a file it reads changed"):
        claim(second, out)


def test_a_batch_that_failed_before_any_frame_leaves_its_folder_free(tmp_path):
    """A failed batch left its state file, so the corrected sweep was refused ("holds
    the frames of another sweep") in a folder with no frame in it."""
    from vkenv.batch import STATE, claim

    out = tmp_path / "out"
    claim(load_sweep(sweep_file(tmp_path, SWEEP)), out)
    assert (out / STATE).is_file() and not list(out.rglob("frame_*"))
    corrected = load_sweep(sweep_file(tmp_path, SWEEP.replace("orbit = 3", "orbit = 4")))
    claim(corrected, out)  # not refused
    assert json.loads((out / STATE).read_text())["sweep"] == corrected.digest
    one = load_sweep(sweep_file(tmp_path, SWEEP.replace('"sphere", "cube"', '"sphere"')))
    claim(one, out)  # one variant: the two variants' empty folders go
    assert sorted(p.name for p in out.iterdir()) == [STATE]


@pytest.mark.slow
def test_the_workers_of_a_killed_batch_stop(tmp_path):
    """The batch itself killed (SIGKILL: no cleanup of its own): its pool's workers stop
    within a second, mid-frame too, and let go of its pipes (a `vkenv batch | tail`
    waited for them). They looked for their parent only while the task queue was empty,
    so a worker holding chunks rendered on for 13 s to 11 minutes."""
    import threading

    # frames large enough that each worker is inside a render when the batch dies
    sweep_path = sweep_file(tmp_path, SWEEP.replace("orbit = 3", "orbit = 40"))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "vkenv.cli", "batch", str(sweep_path), "-o", str(out),
           "--workers", "2", "--chunk", "8", "--size", "640x480"]  # fmt: skip
    env = {**os.environ, "VKENV_VALIDATION": "0"}
    p = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    closed = threading.Event()
    reader = threading.Thread(target=lambda: (p.stderr.read(), closed.set()), daemon=True)
    reader.start()
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(frame_pictures(out)) < 2:
        time.sleep(0.05)
    workers = _workers_of(p.pid)
    assert len(workers) == 2, workers
    p.kill()
    p.wait()
    killed = time.monotonic()

    def running(pid: int) -> bool:  # a zombie waiting to be reaped has stopped
        try:
            return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
        except (OSError, IndexError):
            return False

    while time.monotonic() < killed + 30 and any(running(w) for w in workers):
        time.sleep(0.02)
    stopped = time.monotonic() - killed
    alive = [w for w in workers if running(w)]
    for w in alive:
        os.kill(w, signal.SIGKILL)
    assert not alive, "workers outlived their batch"
    # 0.2 s polls, the exit itself; the bound leaves room for a loaded machine
    assert stopped < 2.0, f"the workers took {stopped:.2f} s to stop"
    assert closed.wait(5), "the batch's stderr stayed open"
    reader.join(5)
    p.stdout.close()
    p.stderr.close()


@pytest.mark.slow
def test_batch_size_sets_every_frame_and_a_folder_of_another_size_is_refused(tmp_path):
    """`batch --size 40x30`: every frame and the manifest at that size; the size is part
    of what the frames depend on, so the same folder at the scene's own size is not
    resumed as if it were the same dataset."""
    sweep_path = sweep_file(tmp_path, SWEEP)
    out = tmp_path / "out"
    res = run_vkenv("batch", sweep_path, "-o", out, "--workers", "1", "--size", "40x30")
    assert res.returncode == 0, res.stderr
    m = json.loads((out / "variant_001" / "transforms.json").read_text())
    assert (m["w"], m["h"]) == (40, 30)
    assert pixels(out / "variant_000" / "frame_00000.png").shape[:2] == (30, 40)
    assert load_sweep(sweep_path, (40, 30)).digest != load_sweep(sweep_path).digest
    res = run_vkenv("batch", sweep_path, "-o", out, "--workers", "1")
    assert res.returncode == 1 and res.stderr.count("\n") == 1, res.stderr
    res = run_vkenv("batch", sweep_path, "-o", tmp_path / "x", "--size", "0x30")
    assert res.returncode == 1 and "--size" in res.stderr
