"""The C heap's policy while a CPU Vulkan driver (lavapipe) renders.

lavapipe executes a submission on its own queue thread, and the thread's malloc arena gives
the memory of every frame back to the kernel when the frame ends: glibc trims a heap's top
once more than the trim threshold (128 KiB until a large block is freed) lies unused there,
and maps anything above the mmap threshold afresh. Measured on the default scene at 512²
(Mesa 25.0.7, 2 cores): 1,100-1,170 page faults a frame (4.5 MiB of zeroed pages, a tenth
of the process's CPU time in the kernel), where the OpenGL backend on the same llvmpipe,
whose work runs on the calling thread's arena, takes none; with the thresholds below, 40.

`keep_frame_memory` raises both thresholds once per process (glibc's `mallopt`), so a
frame's memory stays in the heap for the next one. What it costs: up to `TRIM_BYTES` of
freed memory an arena may hold instead of returning it, and blocks up to `MMAP_BYTES`
served from the heap (glibc's ceiling for that threshold on 64-bit). It is done only for a
CPU device, only where the C library is glibc, and never with ``VKENV_HEAP=system``
(the C library's own policy, as before). Nothing else in vkenv calls `mallopt`.
"""

from __future__ import annotations

import ctypes
import os
import threading

# glibc's mallopt parameters (malloc.h)
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
TRIM_BYTES = 64 << 20
MMAP_BYTES = 32 << 20  # glibc refuses more than HEAP_MAX_SIZE / 2 (32 MiB on 64-bit)

_lock = threading.Lock()
_done: bool | None = None  # None: not tried; else whether the thresholds were raised


def keep_frame_memory(device_type: str) -> bool:
    """Raise the heap's thresholds for a ``device_type`` "CPU" device (once a process);
    whether they are raised now."""
    global _done
    if device_type != "CPU" or os.environ.get("VKENV_HEAP") == "system":
        return bool(_done)
    with _lock:
        if _done is None:
            _done = _raise_thresholds()
        return _done


def _raise_thresholds() -> bool:
    try:
        libc = ctypes.CDLL(None)
        libc.gnu_get_libc_version  # noqa: B018 (raises where the C library is not glibc)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    # mmap first: setting either turns glibc's own adjustment of both off
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_BYTES)) and bool(
        mallopt(M_TRIM_THRESHOLD, TRIM_BYTES)
    )
