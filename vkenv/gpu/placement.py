"""Where a CPU Vulkan driver's (lavapipe's) rasterizer threads run.

llvmpipe rasterizes a frame on threads of its own (named ``llvmpipe-0``, ``-1`` ...), woken
when the frame's triangles are binned. lavapipe bins on its queue thread, and its
rasterizer threads also run for a moment as a submission begins (0.3 ms a frame at 512²),
both on the core the queue thread leaves free: when binning ends, both wake on that one
core, and the kernel's balancer moves one away only at its next tick. Traced with `perf
sched` on the default scene at 512², 1x (Mesa 25.0.7, 2 cores): in most frames both threads
shared one core for 4-10 ms while the other idled, where OpenGL on the same llvmpipe (which
bins on the calling thread) had them on a core each. Pinned and unpinned renderers in one
process, frames interleaved, 30 pairs: the pinned frame 0.90-0.97 of the unpinned one in
four processes (default scene, 512², 1x); 0.97 traced, 1.00 at 4x.

`spread_rasterizers` gives each rasterizer thread that a new device started one core of
those the process may run on (thread k on the k-th, round the list). It is done only on
Linux, only for a CPU device, only where the device has at least as many rasterizer
threads as the process has cores (a batch worker given fewer, ``LP_NUM_THREADS``, keeps
the kernel's placement: its neighbours' threads would share its cores), and never with
``VKENV_PIN=0``. llvmpipe's threads take the frame's tiles from one queue, so a core
busy with other work slows its thread, not the frame's share of tiles it would have
drawn. Nothing else in vkenv sets a thread's affinity.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Set

RASTERIZER_PREFIX = "llvmpipe-"


def thread_ids() -> set[int]:
    """The process's threads now (empty where /proc cannot tell)."""
    try:
        return {int(t) for t in os.listdir("/proc/self/task")}
    except OSError:
        return set()


def _name(tid: int) -> str:
    try:
        with open(f"/proc/self/task/{tid}/comm") as f:
            return f.read().strip()
    except OSError:
        return ""


def rasterizers(tids: Set[int]) -> list[tuple[int, int]]:
    """(number k of ``llvmpipe-k``, thread id) of the rasterizer threads among ``tids``,
    by number."""
    out = []
    for tid in tids:
        name = _name(tid)
        if name.startswith(RASTERIZER_PREFIX) and name[len(RASTERIZER_PREFIX) :].isdigit():
            out.append((int(name[len(RASTERIZER_PREFIX) :]), tid))
    return sorted(out)


def spread_rasterizers(device_type: str, before: Set[int]) -> dict[int, int]:
    """Pin the rasterizer threads started since ``before`` (`thread_ids` taken before the
    device was made) to a core each, for a ``device_type`` "CPU" device; {thread id: core}
    of those pinned (none where the rules above keep the kernel's placement)."""
    if device_type != "CPU" or os.environ.get("VKENV_PIN") == "0":
        return {}
    if not sys.platform.startswith("linux"):
        return {}
    cores = sorted(os.sched_getaffinity(0))
    threads = rasterizers(thread_ids() - set(before))
    if len(cores) < 2 or len(threads) < len(cores):
        return {}
    pinned = {}
    for k, tid in threads:
        core = cores[k % len(cores)]
        try:
            os.sched_setaffinity(tid, {core})
        except OSError:  # the thread ended, or the mask is not ours to set
            continue
        pinned[tid] = core
    return pinned
