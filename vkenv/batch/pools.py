"""Running a sweep: frames handed to a local pool of processes or to Ray actors, their files
written by the caller as each frame comes back (a dead worker is one line, not a hang).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from ..errors import SceneError
from .dataset import check_depth_range, variant_boxes
from .manifest import _intrinsics_check, manifests
from .state import chunks, claim, pending
from .sweep import Frame, Sweep
from .worker import FrameRenderer, _pool_worker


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
    """Render every frame of ``sweep`` not yet in ``folder`` and write the manifests;
    returns a summary (frames rendered, skipped, seconds, frames a second, the manifests
    written)."""
    import time

    from ..images import atomic_write

    _intrinsics_check(sweep)
    boxes = variant_boxes(sweep)
    check_depth_range(sweep, boxes)
    if ray_address:
        from ..errors import require

        require("cluster", "vkenv batch --ray")  # before the folder is made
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
    done = _write_frames(source, folder, durability, on_frame)
    seconds = time.perf_counter() - t0
    if pending(sweep, folder):
        raise SceneError(f"{folder}: frames are missing after the run")
    written = []
    for name, content in manifests(sweep, boxes).items():
        text = json.dumps(content, indent=2) + "\n"
        written.append(atomic_write(folder / name, lambda p, t=text: p.write_text(t)))
    return {
        "manifests": written,
        "rendered": done,
        "skipped": len(sweep.frames) - len(todo),
        "seconds": seconds,
        "frames_per_second": done / seconds if done and seconds > 0 else 0.0,
    }


def _write_frames(
    source: Iterator[tuple[int, dict[str, bytes]]],
    folder: Path,
    durability: str,
    on_frame: Callable[[int], None] | None,
) -> int:
    """Write each frame's files from ``source`` (all of a frame's or none); the frames
    written. ``source`` is closed here whatever stops the loop (a signal while a frame is
    written): the pool's processes are stopped before the error leaves, not whenever the
    generator is freed."""
    import contextlib

    from ..images import OutputSet

    done = 0
    with contextlib.closing(source):
        for index, files in source:
            with OutputSet(durability) as out:
                for name, data in files.items():
                    out.write(folder / name, lambda p, d=data: p.write_bytes(d))
            done += 1
            if on_frame:
                on_frame(index)
    return done


def _here(
    sweep: Sweep, runs: list[list[Frame]], png_level: int
) -> Iterator[tuple[int, dict[str, bytes]]]:
    """The frames rendered in this process, by one renderer closed after the last."""
    from ..errors import ValidationError

    worker = FrameRenderer(sweep, png_level)
    try:
        for r in runs:
            yield from worker.render(r)
    finally:
        leaks = worker.close()
    if leaks:
        raise ValidationError(leaks)


def _local_results(
    sweep: Sweep, runs: list[list[Frame]], workers: int, png_level: int
) -> Iterator[tuple[int, dict[str, bytes]]]:
    """The frames rendered by ``workers`` processes (spawned: a Vulkan device does not
    survive fork), each drawing with its share of the cores; at most two chunks a worker
    wait at once, so memory stays bounded. An error or a signal here stops them."""
    from ..errors import ValidationError

    if not runs:
        return
    if workers == 1:  # no process to start: render here
        yield from _here(sweep, runs, png_level)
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
        if closed < len(procs):
            # chunks no process will read: exit without flushing them into the pipe (its
            # feeder thread, blocked on a full pipe, would hold the exit for ever)
            tasks.cancel_join_thread()
        _stop(procs, results, part_way=closed < len(procs))


def _stop(procs: list, results: Any, part_way: bool) -> None:
    """Wait for the pool's processes to end; stopped ``part_way``, terminate them first
    (what they render is never written). Meanwhile the results are drained: a process
    cannot exit while its last words still wait in the queue's pipe (a terminated worker
    that cleans up puts its teardown's messages there, and the parent that stopped reading
    waited 30 s a worker for it). One still alive after 30 s is killed."""
    import contextlib
    import queue
    import time

    if part_way:
        for p in procs:
            if p.is_alive():
                p.terminate()
    deadline = time.monotonic() + 30
    while any(p.is_alive() for p in procs) and time.monotonic() < deadline:
        with contextlib.suppress(queue.Empty):
            results.get(timeout=0.1)
    for p in procs:
        if p.is_alive():
            p.kill()
        p.join(5)


def _next_result(results: Any, procs: list, closed: int) -> tuple[str, Any]:
    """The pool's next message; a worker that died without closing (the OOM killer, a
    driver's crash) is a one-line error instead of a wait for ever."""
    import queue

    from ..errors import GpuError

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


def _actor_class(ray: Any, per: int) -> Any:
    """The Ray actor: a `FrameRenderer` on ``per`` CPUs drawing with that many threads."""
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

    return Actor


def _ray_get(ray: Any, refs: Any, address: str) -> Any:
    """ray.get, a worker's failure as one line (vkenv's own errors as they were)."""
    from ..errors import GpuError, VkenvError

    try:
        return ray.get(refs)
    except ray.exceptions.RayError as exc:
        cause = getattr(exc, "cause", None)
        if isinstance(cause, VkenvError):
            raise cause from None
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else repr(exc)
        raise GpuError(f"--ray {address}: a worker failed: {first}") from None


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
    from ..errors import optional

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

        Actor = _actor_class(ray, per)

        def get(refs: Any) -> Any:
            return _ray_get(ray, refs, address)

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
            from ..errors import ValidationError

            raise ValidationError(leaks)
    finally:
        ray.shutdown()
