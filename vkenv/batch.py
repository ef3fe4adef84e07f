"""Batch renders and datasets (`vkenv batch`): a sweep of cameras, environments, materials
and shapes rendered into numbered frames (PNG, and an EXR of the AOVs when asked), with a
manifest of every frame's camera in the convention NeRF datasets use (``transforms.json``:
intrinsics, and a camera-to-world matrix with the camera looking down its -Z, +Y up).

The frames are rendered by workers — processes of a local pool, or Ray actors on a cluster
(`run_ray`) — each with its own Vulkan device; they return each frame's encoded files and
the caller writes them, each frame's files as one `OutputSet`: a frame is there whole or
not at all. A second run into the same folder renders only the frames that are missing
(`pending`), and refuses a folder that holds another sweep's frames. The manifest is
written last, when every frame is there.

A sweep file (TOML; relative paths are relative to its folder)::

    scene = "scene.toml"              # the base scene (default: the shipped one)
    aovs = ["depth", "normal"]        # an EXR beside each frame (default: none)
    objects = ["sphere", "cube"]      # shapes for the scene's first object (default: its own)
    [cameras]
    orbit = 24                        # frames on an orbit about the camera's target ...
    elevations = [0.0, 30.0]          # ... at these elevations, in degrees (default [0])
    # list = [{ eye = [0, 1, 4], target = [0, 0, 0] }, ...]   # or cameras given one by one
    [[environments]]                  # each an [environment] table (default: the scene's)
    source = "sky"
    [[materials]]                     # each a material for every object (default: theirs)
    model = "mirror"
    kr = "gold"

The frames are every (environment, material, shape) variant times every camera, in that
order: frame ``i`` is ``frame_{i:05d}.png``.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import SceneError
from .scene import (
    Camera,
    Environment,
    Scene,
    default_scene,
    input_files,
    load_scene,
    parse_material,
    read_toml,
)
from .schema import Where, build, table

SWEEP_KEYS = ("scene", "aovs", "objects", "cameras", "environments", "materials")
MAX_FRAMES = 1_000_000
STATE = ".vkenv-batch.json"  # which sweep a folder's frames belong to
MANIFEST = "transforms.json"


@dataclass(frozen=True)
class Frame:
    """One frame: its number, the variant (scene) it renders, and its camera."""

    index: int
    variant: int
    camera: Camera

    @property
    def name(self) -> str:
        return f"frame_{self.index:05d}"


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: one scene a variant, what each variant is, every frame."""

    scenes: tuple[Scene, ...]
    variants: tuple[dict, ...]
    frames: tuple[Frame, ...]
    aovs: tuple[str, ...]
    digest: str  # of what the frames depend on: a folder's frames are this sweep's or not
    origin: str

    def files(self, frame: Frame) -> tuple[str, ...]:
        """The files of ``frame``, by name."""
        return (f"{frame.name}.png",) + ((f"{frame.name}.exr",) if self.aovs else ())


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file; errors name the file and the field."""
    path = Path(path)
    data = read_toml(path, "sweep")
    try:
        return sweep_from_dict(data, str(path), path.resolve().parent)
    except RecursionError:
        raise SceneError(f"{path}: nested too deeply to be a sweep file") from None


def _list(data: dict, key: str, at: Where) -> list:
    value = data.get(key, [])
    if not isinstance(value, list):
        at.fail("must be an array", key)
    return value


def _local(value: Any, base: Path) -> Any:
    """A file name in the sweep, relative to the sweep's folder (built-in names stay)."""
    if isinstance(value, str) and (base / value).exists():
        return str((base / value).resolve())
    return value


def sweep_from_dict(data: dict, origin: str = "<sweep>", base: Path | None = None) -> Sweep:
    """A `Sweep` from the TOML structure (see the module's docstring)."""
    from .geometry import SHAPES
    from .renderer import AOVS

    base = base or Path.cwd()
    at = Where(origin, "")
    data = table(data, at, SWEEP_KEYS)
    if "scene" in data:
        if not isinstance(data["scene"], str):
            at.fail("must be a scene file name", "scene")
        scene = load_scene(_local(data["scene"], base))
    else:
        scene = default_scene()
    aovs = _list(data, "aovs", at)
    for i, name in enumerate(aovs):
        if name not in AOVS:
            Where(origin, "aovs").fail(f"unknown AOV {name!r}; allowed: {', '.join(AOVS)}", str(i))
    envs = []
    for i, e in enumerate(_list(data, "environments", at)):
        where = Where(origin, f"environments[{i}]")
        if not isinstance(e, dict):
            where.fail("must be an environment table")
        envs.append(build(Environment, {**e, "source": _local(e.get("source"), base)}
                          if "source" in e else e, where))  # fmt: skip
    envs = envs or [scene.environment]
    materials = [
        parse_material(m, f"materials[{i}]", origin)
        for i, m in enumerate(_list(data, "materials", at))
    ] or [None]
    shapes = _list(data, "objects", at) or [None]
    for i, s in enumerate(shapes):
        if s is not None and s not in SHAPES:
            allowed = ", ".join(SHAPES)
            Where(origin, "objects").fail(f"unknown shape {s!r}; allowed: {allowed}", str(i))
    if not scene.objects and shapes != [None]:
        at.fail("the scene has no object to give a shape", "objects")
    # the frame limit, before a camera is made (a sweep of 10^9 is refused at once)
    count = len(envs) * len(materials) * len(shapes)
    cams = data.get("cameras", {})
    cameras = _cameras(cams, scene, Where(origin, "cameras"), MAX_FRAMES // count)
    scenes, variants = [], []
    for (ei, env), (mi, mat), shape in itertools.product(
        enumerate(envs), enumerate(materials), shapes
    ):
        objs = list(scene.objects)
        if mat is not None:
            objs = [replace(o, material=mat) for o in objs]
        if shape is not None:
            objs[0] = replace(objs[0], shape=shape, mesh=None)
        scenes.append(replace(scene, environment=env, objects=tuple(objs)))
        variants.append(
            {
                "environment": ei,
                "material": mi if mat is not None else None,
                "shape": shape or (objs[0].shape if objs else None),
            }
        )
    frames = tuple(
        Frame(i, v, cam)
        for i, (v, cam) in enumerate(itertools.product(range(len(scenes)), cameras))
    )
    # what the frames depend on: the variants' scenes, the AOVs, and every camera's numbers
    # as bytes (a repr of 10^6 cameras took most of a minute)
    numbers = np.array([(*c.eye, *c.target, *c.up, c.fov_y, c.near, c.far) for c in cameras])
    described = repr((scenes, tuple(aovs), _input_files(scenes))).encode()
    digest = hashlib.sha256(described + numbers.astype(np.float64).tobytes()).hexdigest()
    return Sweep(tuple(scenes), tuple(variants), frames, tuple(aovs), digest, origin)


def _input_files(scenes: Sequence[Scene]) -> list[tuple[str, str]]:
    """(path, content digest) of every file the scenes read (`vkenv.scene.input_files`):
    a frame depends on what the files hold, so a file changed between two runs makes
    another sweep (the resumed run mixed old and new frames)."""
    paths = {p for sc in scenes for p in input_files(sc)}
    return [(str(p), _file_digest(p)) for p in sorted(paths)]


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def _cameras(data: Any, scene: Scene, at: Where, limit: int = MAX_FRAMES) -> list[Camera]:
    """The sweep's cameras; at most ``limit`` of them (the frame limit over the variants),
    refused before any is made."""
    from .transforms import orbit, rotation

    def too_many(n: int, key: str) -> None:
        if n > limit:
            at.fail(
                f"{n} cameras make over {MAX_FRAMES} frames with the sweep's variants "
                f"(a sweep has at most {MAX_FRAMES} frames)",
                key,
            )

    data = table(data, at, ("orbit", "elevations", "list"))
    if "list" in data:
        if "orbit" in data or "elevations" in data:
            at.fail("give a list of cameras or an orbit, not both", "list")
        given = data["list"]
        if not isinstance(given, list) or not given:
            at.fail("must be a non-empty array of camera tables", "list")
        too_many(len(given), "list")
        return [
            build(Camera, c, Where(at.origin, f"cameras.list[{i}]")) for i, c in enumerate(given)
        ]
    n = data.get("orbit", 1)
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_FRAMES:
        at.fail(f"must be an integer in [1, {MAX_FRAMES}], got {n!r}", "orbit")
    elevations = data.get("elevations", [0.0])
    if not isinstance(elevations, list) or not elevations:
        at.fail("must be a non-empty array of angles in degrees", "elevations")
    too_many(n * len(elevations), "orbit")
    cam = scene.camera
    rel = np.asarray(cam.eye, float) - np.asarray(cam.target, float)
    side = np.cross(np.asarray(cam.up, float), rel)
    out = []
    for i, e in enumerate(elevations):
        if not isinstance(e, (int, float)) or isinstance(e, bool) or not -89 <= e <= 89:
            Where(at.origin, f"{at.where}.elevations").fail(
                f"must be a number of degrees in [-89, 89], got {e!r}", str(i)
            )
        if np.linalg.norm(side) < 1e-9:
            at.fail("the scene's camera looks along its up vector: no orbit", "orbit")
        # raise the eye by e degrees towards up (about the axis across the view)
        lifted = rotation(side, -float(e)) @ rel + np.asarray(cam.target, float)
        eyes = orbit(lifted, cam.target, cam.up, 360.0 * np.arange(n) / n)
        out += [_orbit_camera(cam, eye) for eye in eyes.tolist()]
    return out


def _orbit_camera(cam: Camera, eye: list[float]) -> Camera:
    """``cam`` moved to ``eye`` on its orbit, without validating it again: turning the eye
    about the up axis through the target keeps its distance and its angle to up, so what
    made ``cam`` valid holds (validation cost 0.1 ms a camera: a 10^6-frame sweep's 100 s)."""
    moved = object.__new__(Camera)
    moved.__dict__.update(cam.__dict__, eye=tuple(eye))
    return moved


# -- what is written --------------------------------------------------------------------


def pending(sweep: Sweep, folder: Path) -> list[Frame]:
    """The frames whose files are not all in ``folder``."""
    have = set(os.listdir(folder)) if folder.is_dir() else set()
    return [f for f in sweep.frames if not all(n in have for n in sweep.files(f))]


def claim(sweep: Sweep, folder: Path) -> None:
    """Make ``folder`` this sweep's (made if missing): refuse one holding another sweep's
    frames; remove what a killed run left half-written (temporary files)."""
    from .images import atomic_write

    folder.mkdir(parents=True, exist_ok=True)
    state = folder / STATE
    frames_there = any(n.startswith("frame_") for n in os.listdir(folder))
    if state.is_file() and not frames_there:
        state.unlink()  # a run that failed before its first frame: the folder is free
    if state.is_file():
        try:
            theirs = json.loads(state.read_text()).get("sweep")
        except (OSError, ValueError):
            theirs = None
        if theirs != sweep.digest:
            raise SceneError(
                f"{folder}: holds the frames of another sweep ({STATE}), or of this one "
                "before a file it reads changed; write this one into a new folder"
            )
    elif frames_there:
        raise SceneError(f"{folder}: holds frames of no known sweep; use an empty folder")
    for n in os.listdir(folder):
        if n.startswith(".frame_") and ".part" in n:
            (folder / n).unlink(missing_ok=True)
    if not state.is_file():
        info = {"sweep": sweep.digest, "origin": sweep.origin, "frames": len(sweep.frames)}
        atomic_write(state, lambda p: p.write_text(json.dumps(info, indent=2) + "\n"))


def manifest(sweep: Sweep) -> dict:
    """``transforms.json``: the intrinsics (every variant renders the same picture size)
    and each frame's file, camera-to-world matrix and variant."""
    from .transforms import look_at

    r = sweep.scenes[0].render
    w, h = r.width, r.height
    frames = []
    fovs = set()
    for f in sweep.frames:
        c = f.camera
        fovs.add(c.fov_y)
        entry = {
            "file_path": f"{f.name}.png",
            "transform_matrix": np.linalg.inv(look_at(c.eye, c.target, c.up)).tolist(),
            "fov_y": c.fov_y,
            **sweep.variants[f.variant],
        }
        if sweep.aovs:
            entry["aov_path"] = f"{f.name}.exr"
        frames.append(entry)
    fov_y = math.radians(frames[0]["fov_y"]) if len(fovs) == 1 else None
    out: dict[str, Any] = {"w": w, "h": h, "cx": w / 2, "cy": h / 2}
    if fov_y is not None:  # one field of view: the shared intrinsics NeRF loaders read
        fl = (h / 2) / math.tan(fov_y / 2)
        out.update(
            camera_angle_y=fov_y,
            camera_angle_x=2 * math.atan((w / 2) / fl),
            fl_x=fl,
            fl_y=fl,
        )
    out["aovs"] = list(sweep.aovs)
    out["frames"] = frames
    return out


def _intrinsics_check(sweep: Sweep) -> None:
    sizes = {(s.render.width, s.render.height) for s in sweep.scenes}
    if len(sizes) > 1:
        raise SceneError(f"{sweep.origin}: its variants render different sizes {sorted(sizes)}")


# -- rendering ----------------------------------------------------------------------------


def chunks(sweep: Sweep, frames: Sequence[Frame], size: int) -> list[list[Frame]]:
    """``frames`` in runs of at most ``size`` of one variant (a worker keeps one renderer
    a variant)."""
    out: list[list[Frame]] = []
    for _, group in itertools.groupby(sorted(frames, key=lambda f: f.index), lambda f: f.variant):
        group = list(group)
        out += [group[i : i + size] for i in range(0, len(group), size)]
    return out


class FrameRenderer:
    """What a worker keeps: a device and the renderer of the last variant it rendered.
    Renders frames to their encoded files. One thread at a time."""

    def __init__(self, sweep: Sweep, png_level: int, device: Any = None):
        self.sweep, self.png_level, self.device = sweep, png_level, device
        self._ctx: Any = None
        self._renderer: Any = None
        self._aov_renderer: Any = None  # AOVs are float: a float-output renderer makes them
        self._variant: int | None = None

    def render(self, frames: Sequence[Frame]) -> list[tuple[int, dict[str, bytes]]]:
        from concurrent.futures import ThreadPoolExecutor

        from .gpu import Context
        from .renderer import Renderer

        if self._ctx is None:
            self._ctx = Context(self.device)
        out = []
        with ThreadPoolExecutor(1, thread_name_prefix="vkenv-encode") as pool:
            futures = []
            for f in frames:
                if f.variant != self._variant:
                    self._close_renderers()
                    scene = self.sweep.scenes[f.variant]
                    self._renderer = Renderer(scene, context=self._ctx)
                    if self.sweep.aovs:
                        self._aov_renderer = Renderer(scene, context=self._ctx, float_output=True)
                    self._variant = f.variant
                pixels = self._renderer.render(f.camera)
                aovs = None
                if self._aov_renderer is not None:
                    aovs = self._aov_renderer.aovs(self.sweep.aovs, f.camera)
                futures.append((f.index, pool.submit(self._encode, f, pixels, aovs)))
            out = [(i, fut.result()) for i, fut in futures]
        self._raise_messages()
        return out

    def _raise_messages(self) -> None:
        """Under validation, what the layer reported (in this worker) is an error."""
        from .errors import ValidationError

        if self._ctx is not None and self._ctx.messages:
            messages, self._ctx.messages[:] = list(self._ctx.messages), []
            raise ValidationError(messages)

    def _encode(self, f: Frame, pixels: np.ndarray, aovs: dict | None) -> dict[str, bytes]:
        from .images import encode_png

        files = {f"{f.name}.png": encode_png(pixels, self.png_level)}
        if aovs is not None:
            files[f"{f.name}.exr"] = aov_exr(aovs)
        return files

    def _close_renderers(self) -> None:
        for r in (self._renderer, self._aov_renderer):
            if r is not None:
                r.close()
        self._renderer = self._aov_renderer = None
        self._variant = None

    def close(self) -> list[str]:
        """Destroy everything; the validation messages the teardown drew (leaks)."""
        from .gpu.instance import reported

        before = reported.count
        self._close_renderers()
        if self._ctx is not None:
            self._ctx.close()
            self._ctx = None
        return reported.messages[before:] if reported.count > before else []


def aov_exr(aovs: dict[str, np.ndarray]) -> bytes:
    """An EXR of a frame's AOV channels (``depth``, ``normal.X`` ...: `write_float`)."""
    import tempfile

    from .images import write_float

    with tempfile.TemporaryDirectory(prefix="vkenv-aov-") as tmp:
        p = Path(tmp) / "f.exr"
        write_float(p, None, aovs)
        return p.read_bytes()


def _next_task(tasks: Any, parent: int) -> Any:
    """The next chunk, or None to stop: also when the parent has gone (killed: no one
    would read what this worker renders, and it would wait on the queue for ever)."""
    import queue

    while True:
        try:
            return tasks.get(timeout=1.0)
        except queue.Empty:
            if os.getppid() != parent:
                return None


def _pool_worker(
    sweep: Sweep, png_level: int, threads: int, tasks: Any, results: Any, parent: int
) -> None:
    """A process of the local pool: chunks of frames in, their files out, until told to
    stop; then its validation messages of the teardown. The parent decides on signals."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ["LP_NUM_THREADS"] = str(threads)
    worker = FrameRenderer(sweep, png_level)
    try:
        while (chunk := _next_task(tasks, parent)) is not None:
            try:
                results.put(("frames", worker.render(chunk)))
            except Exception as exc:  # the parent raises it
                results.put(("error", exc))
                return
    finally:
        results.put(("closed", worker.close()))


def default_workers(frames: int) -> int:
    """Local worker processes: one a core, each drawing with one thread, for a sweep long
    enough to pay for starting them (16 frames a core); else one, drawing with every core.
    Measured on 2 cores, 640x480 (benchmarks/bench_batch.py): 96 frames 10.2 frames/s with
    two workers against 8.9 with one; 24 frames 6.9 against 7.9."""
    cores = os.cpu_count() or 1
    return cores if frames >= 16 * cores else 1


def run(
    sweep: Sweep,
    folder: Path,
    *,
    workers: int | None = None,
    ray_address: str | None = None,
    png_level: int = 1,
    durability: str = "set",
    chunk: int = 4,
    on_frame: Callable[[int], None] | None = None,
) -> dict:
    """Render every frame of ``sweep`` not yet in ``folder`` and write the manifest;
    returns a summary (frames rendered, skipped, seconds, frames a second)."""
    import time

    from .images import OutputSet, atomic_write

    _intrinsics_check(sweep)
    if ray_address:
        _check_address(ray_address)
    claim(sweep, folder)
    todo = pending(sweep, folder)
    t0 = time.perf_counter()
    runs = chunks(sweep, todo, chunk)
    source = (
        _ray_results(sweep, runs, ray_address, workers, png_level)
        if ray_address
        else _local_results(sweep, runs, workers or default_workers(len(todo)), png_level)
    )
    done = 0
    for index, files in source:
        with OutputSet(durability) as out:  # one frame's files: all or none
            for name, data in files.items():
                out.write(folder / name, lambda p, d=data: p.write_bytes(d))
        done += 1
        if on_frame:
            on_frame(index)
    seconds = time.perf_counter() - t0
    if pending(sweep, folder):
        raise SceneError(f"{folder}: frames are missing after the run")
    text = json.dumps(manifest(sweep), indent=2) + "\n"
    atomic_write(folder / MANIFEST, lambda p: p.write_text(text))
    return {
        "rendered": done,
        "skipped": len(sweep.frames) - len(todo),
        "seconds": seconds,
        "frames_per_second": done / seconds if done and seconds > 0 else 0.0,
    }


def _local_results(
    sweep: Sweep, runs: list[list[Frame]], workers: int, png_level: int
) -> Iterator[tuple[int, dict[str, bytes]]]:
    """The frames rendered by ``workers`` processes (spawned: a Vulkan device does not
    survive fork), each drawing with its share of the cores; at most two chunks a worker
    wait at once, so memory stays bounded. An error or a signal here stops them."""
    from .errors import ValidationError

    if not runs:
        return
    if workers == 1:  # no process to start: render here
        worker = FrameRenderer(sweep, png_level)
        try:
            for r in runs:
                yield from worker.render(r)
        finally:
            leaks = worker.close()
        if leaks:
            raise ValidationError(leaks)
        return
    import multiprocessing

    mp = multiprocessing.get_context("spawn")
    tasks, results = mp.Queue(), mp.Queue()
    threads = max(1, (os.cpu_count() or 1) // workers)
    procs = [
        mp.Process(
            target=_pool_worker, args=(sweep, png_level, threads, tasks, results, os.getpid())
        )
        for _ in range(min(workers, len(runs)))
    ]
    for p in procs:
        p.start()
    queue, closed, leaks = list(runs), 0, []

    def feed() -> None:
        """The next chunk to the pool; after the last, a stop for every process."""
        tasks.put(queue.pop(0))
        if not queue:
            for _ in procs:
                tasks.put(None)

    try:
        for _ in range(min(len(queue), 2 * len(procs))):
            feed()
        while closed < len(procs):
            kind, value = _next_result(results, procs, closed)
            if kind == "error":
                raise value
            if kind == "closed":
                closed += 1
                leaks += value
                continue
            yield from value
            if queue:
                feed()
        if leaks:
            raise ValidationError(leaks)
    finally:
        for p in procs:
            if p.is_alive() and closed < len(procs):
                p.terminate()  # stopped part way: what they render is never written
        for p in procs:
            p.join(30)


def _next_result(results: Any, procs: list, closed: int) -> tuple[str, Any]:
    """The pool's next message; a worker that died without closing (the OOM killer, a
    driver's crash) is a one-line error instead of a wait for ever."""
    import queue

    from .errors import GpuError

    while True:
        try:
            return results.get(timeout=0.25)
        except queue.Empty:
            pass
        dead = [p for p in procs if p.exitcode not in (None, 0)]
        gone = [p for p in procs if p.exitcode == 0]
        if dead or len(gone) > closed:  # one ended with no word: what it held is lost
            try:  # its last words may have come in the meantime
                return results.get(timeout=0.25)
            except queue.Empty:
                pass
            p = (dead or gone)[0]
            how = f"exit status {p.exitcode}"
            if p.exitcode < 0:
                import signal

                how = signal.Signals(-p.exitcode).name
            raise GpuError(
                f"batch: worker process {p.pid} died ({how}) before its frames were done; "
                "the frames written so far are kept: run the batch again to resume"
            )


def _check_address(address: str) -> None:
    """A host:port Ray address answers, or a one-line error now (Ray itself retries for
    minutes before it gives up on an address where nothing listens)."""
    import socket

    if address in ("auto", "local"):
        return
    host, _, port = address.rpartition(":")
    if not host or not (port.isascii() and port.isdigit() and 0 < int(port) < 65536):
        raise SceneError(f"--ray {address}: not an address (host:port, auto or local)")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as exc:
        raise SceneError(f"--ray {address}: nothing answers there ({exc})") from None


def _ray_results(
    sweep: Sweep,
    runs: list[list[Frame]],
    address: str,
    workers: int | None,
    png_level: int,
) -> Iterator[tuple[int, dict[str, bytes]]]:
    """The frames rendered by Ray actors on the cluster at ``address`` ("auto": the one
    this machine runs; "local": a new one in this process), one device each; each actor
    takes two CPUs (one where the cluster has fewer) and draws with that many threads."""
    from .errors import GpuError, VkenvError, optional

    ray = optional("ray", "cluster", "vkenv batch --ray")
    if not runs:
        return
    kwargs: dict[str, Any] = {"log_to_driver": False, "include_dashboard": False}
    if address != "local":
        kwargs["address"] = address
    try:
        ray.init(**kwargs)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise SceneError(f"--ray {address}: cannot join the cluster ({exc})") from None
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        per = 2 if cpus >= 2 else 1
        n = workers or max(1, cpus // per)

        env = {"LP_NUM_THREADS": str(per)}
        if os.environ.get("VKENV_VALIDATION"):  # the actors' devices run under it too
            env["VKENV_VALIDATION"] = os.environ["VKENV_VALIDATION"]

        @ray.remote(num_cpus=per, runtime_env={"env_vars": env})
        class Actor:
            def __init__(self, sweep: Sweep, png_level: int):
                self.worker = FrameRenderer(sweep, png_level)

            def render(self, frames: list[Frame]) -> list:
                return self.worker.render(frames)

            def close(self) -> list[str]:
                return self.worker.close()

        def get(refs: Any) -> Any:
            """ray.get, a worker's failure as one line (vkenv's own errors as they were)."""
            try:
                return ray.get(refs)
            except ray.exceptions.RayError as exc:
                cause = getattr(exc, "cause", None)
                if isinstance(cause, VkenvError):
                    raise cause from None
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else repr(exc)
                raise GpuError(f"--ray {address}: a worker failed: {first}") from None

        handle = ray.put(sweep)
        actors = [Actor.remote(handle, png_level) for _ in range(min(n, len(runs)))]
        queue = list(runs)
        running = {}
        for a in actors:
            if queue:
                running[a.render.remote(queue.pop(0))] = a
        while running:
            ready, _ = ray.wait(list(running), num_returns=1)
            for ref in ready:
                actor = running.pop(ref)
                yield from get(ref)
                if queue:
                    running[actor.render.remote(queue.pop(0))] = actor
        leaks = [m for ms in get([a.close.remote() for a in actors]) for m in ms]
        if leaks:
            from .errors import ValidationError

            raise ValidationError(leaks)
    finally:
        ray.shutdown()
