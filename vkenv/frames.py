"""Frames in flight: pictures handed over as they are rendered are encoded and written by
worker threads while the next ones render, into one `OutputSet` (every frame lands, or
none does). PNG encoding (zlib) and file writes release the GIL, and so does the wait for
the device, so on two cores the encoding of frame i overlaps the rendering of frame i + 1.

At most ``depth`` frames wait for a worker at once: `FrameWriter.put` blocks beyond that,
so memory stays at ``depth`` pictures however long the sequence. An error in a worker
is raised by the next `put` (or by `close`); an exception in the caller (Ctrl-C, SIGTERM
through `vkenv.signals`) drops the frames not yet started, waits for those being written
and leaves the `OutputSet` to discard everything.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from .images import PNG_LEVEL, OutputSet, write_image


def default_writers() -> int:
    """Encoding threads: one a core, at most four (the renderer needs the rest)."""
    return max(1, min(4, os.cpu_count() or 1))


class FrameWriter:
    """Write frames into ``out`` from ``workers`` threads, ``depth`` frames at most in
    flight. Not for sharing between threads (one caller puts the frames)."""

    def __init__(
        self,
        out: OutputSet,
        *,
        workers: int | None = None,
        depth: int | None = None,
        png_level: int = PNG_LEVEL,
    ):
        self.out, self.png_level = out, png_level
        self.workers = workers or default_writers()
        self.depth = depth or self.workers + 1
        self._slots = threading.BoundedSemaphore(self.depth)
        self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix="vkenv-write")
        self._futures: list[Future] = []
        self.written: list[Path] = []

    def put(self, path: str | Path, pixels: np.ndarray, aovs: dict | None = None) -> None:
        """Queue ``pixels`` (a picture the caller will not touch again) to be written as
        ``path`` (PNG, EXR or .npy by its suffix)."""
        self._raise_failed()
        self._slots.acquire()
        try:
            fut = self._pool.submit(self._write, Path(path), pixels, aovs)
        except BaseException:
            self._slots.release()
            raise
        fut.add_done_callback(lambda _: self._slots.release())
        self._futures.append(fut)

    def _write(self, path: Path, pixels: np.ndarray, aovs: dict | None) -> Path:
        return write_image(path, pixels, self.out, png_level=self.png_level, aovs=aovs)

    def _raise_failed(self) -> None:
        for f in self._futures:
            if f.done() and f.exception() is not None:
                raise f.exception()  # type: ignore[misc]

    def close(self) -> list[Path]:
        """Wait for every frame; the written paths in the order they were put."""
        self._pool.shutdown(wait=True)
        self._raise_failed()
        self.written = [f.result() for f in self._futures]
        return self.written

    def abandon(self) -> None:
        """Drop the frames no worker has started and wait for the ones being written."""
        self._pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> FrameWriter:
        return self

    def __exit__(self, kind: Any, *exc: object) -> None:
        if kind is None:
            self.close()
        else:
            self.abandon()
