"""A worker: one renderer (its own Vulkan device) rendering frames into encoded files, and
the loop a pool process runs it in.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .sweep import Frame, Sweep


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

        from ..gpu import Context
        from ..renderer import Renderer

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
                    if self.sweep.render_aovs():
                        self._aov_renderer = Renderer(scene, context=self._ctx, float_output=True)
                    self._variant = f.variant
                pixels = self._renderer.render(f.camera)
                aovs = None
                if self._aov_renderer is not None:
                    aovs = self._aov_renderer.aovs(self.sweep.render_aovs(), f.camera)
                futures.append((f.index, pool.submit(self._encode, f, pixels, aovs)))
            out = [(i, fut.result()) for i, fut in futures]
        self._raise_messages()
        return out

    def _raise_messages(self) -> None:
        """Under validation, what the layer reported (in this worker) is an error."""
        from ..errors import ValidationError

        if self._ctx is not None and self._ctx.messages:
            messages, self._ctx.messages[:] = list(self._ctx.messages), []
            raise ValidationError(messages)

    def _encode(self, f: Frame, pixels: np.ndarray, aovs: dict | None) -> dict[str, bytes]:
        """The frame's files (`Sweep.files`), by their names in the output folder."""
        from ..images import encode_png

        files = {f"{f.name}.png": encode_png(pixels, self.png_level)}
        if aovs is not None:
            if self.sweep.aovs:
                files[f"{f.name}.exr"] = aov_exr({n: aovs[n] for n in self.sweep.aovs})
            files.update(self.sweep.dataset.encode(f.name, aovs, self.png_level))
        sub = self.sweep.folder(f.variant)
        return {f"{sub}/{n}" if sub else n: data for n, data in files.items()}

    def _close_renderers(self) -> None:
        for r in (self._renderer, self._aov_renderer):
            if r is not None:
                r.close()
        self._renderer = self._aov_renderer = None
        self._variant = None

    def close(self) -> list[str]:
        """Destroy everything; the validation messages the teardown drew (leaks)."""
        from ..gpu.instance import reported

        before = reported.count
        self._close_renderers()
        if self._ctx is not None:
            self._ctx.close()
            self._ctx = None
        return reported.messages[before:] if reported.count > before else []


def aov_exr(aovs: dict[str, np.ndarray]) -> bytes:
    """An EXR of a frame's AOV channels (``depth``, ``normal.X`` ...: `write_float`)."""
    import tempfile

    from ..images import write_float

    with tempfile.TemporaryDirectory(prefix="vkenv-aov-") as tmp:
        p = Path(tmp) / "f.exr"
        write_float(p, None, aovs)
        return p.read_bytes()


PARENT_POLL_S = 0.2


def _watch_parent(parent: int) -> None:
    """End this process at once (mid-frame too) when the parent that started it has gone:
    a killed batch (SIGKILL, the OOM killer) reads nothing more, and a worker left running
    would hold its stdout and stderr (a ``| tail`` waits) and render for minutes."""
    import threading
    import time

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)  # nothing it holds is anyone's now; the OS frees the device's memory

    threading.Thread(target=watch, name="vkenv-parent-watch", daemon=True).start()


def _pool_worker(
    sweep: Sweep, png_level: int, threads: int, tasks: Any, results: Any, parent: int
) -> None:
    """A process of the local pool: chunks of frames in, their files out, until told to
    stop; then its validation messages of the teardown. The parent decides on signals."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _watch_parent(parent)
    os.environ["LP_NUM_THREADS"] = str(threads)
    worker = FrameRenderer(sweep, png_level)
    try:
        while (chunk := tasks.get()) is not None:  # a gone parent: `_watch_parent`
            try:
                results.put(("frames", worker.render(chunk)))
            except Exception as exc:  # the parent raises it
                results.put(("error", exc))
                return
    finally:
        results.put(("closed", worker.close()))
