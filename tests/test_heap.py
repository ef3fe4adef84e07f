"""The heap's policy under lavapipe (vkenv/gpu/heap.py): a frame's memory stays mapped.

Counted, not timed: the minor page faults a frame takes, in a fresh process each way (the
thresholds are a process's once set). With glibc's own policy lavapipe's queue thread
maps its frame memory afresh every submission; with vkenv's, it keeps it.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import pytest

from vkenv.gpu.heap import keep_frame_memory

FRAMES = r"""
import hashlib, json, resource, sys
from dataclasses import replace
from vkenv import Renderer, default_scene
s = default_scene()
s = replace(s, render=replace(s.render, width=384, height=384, samples=1))
with Renderer(s) as r:
    for _ in range(3):
        r.render()  # warm: pipelines, the first frame's allocations
    faults, digests = [], set()
    for _ in range(6):
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        digests.add(hashlib.sha256(r.render().tobytes()).hexdigest())
        faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
    kept = r.ctx.heap_kept if r.ctx.info.type == "CPU" else None
print(json.dumps({"kept": kept, "faults": sorted(faults)[3], "digests": sorted(digests)}))
"""


def _frames(heap: str | None) -> dict:
    env = dict(os.environ)
    env.pop("VKENV_HEAP", None)
    if heap is not None:
        env["VKENV_HEAP"] = heap
    done = subprocess.run(
        [sys.executable, "-c", FRAMES], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_only_a_cpu_device_changes_the_heap(monkeypatch):
    """The thresholds are raised once a process, for a CPU device, unless VKENV_HEAP says
    the C library's own policy."""
    from vkenv.gpu import heap

    calls = []
    monkeypatch.setattr(heap, "_raise_thresholds", lambda: calls.append(1) or True)
    monkeypatch.setattr(heap, "_done", None)  # this process's record of it, as if fresh
    monkeypatch.setenv("VKENV_HEAP", "system")
    assert keep_frame_memory("CPU") is False and calls == []
    monkeypatch.delenv("VKENV_HEAP")
    # a GPU's frames live in its own memory: the heap keeps the C library's policy
    assert keep_frame_memory("DISCRETE_GPU") is False and calls == []
    assert keep_frame_memory("CPU") is True and calls == [1]
    assert keep_frame_memory("CPU") is True and calls == [1]  # once a process
    assert keep_frame_memory("DISCRETE_GPU") is True  # raised already: it says so


@pytest.mark.vulkan
@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="the policy is glibc's mallopt")
def test_lavapipe_frames_keep_their_memory():
    kept, system = _frames(None), _frames("system")
    if kept["kept"] is None:
        pytest.skip("the device chosen is not a CPU device")
    assert kept["kept"] is True and system["kept"] is False
    # the same bytes either way, every frame
    assert len(kept["digests"]) == 1 and kept["digests"] == system["digests"]
    # measured on the default scene at 384², 1x (Mesa 25.0.7): 1,230 faults a frame
    # under glibc's policy, none under vkenv's
    assert system["faults"] > 200, system
    assert kept["faults"] * 4 < system["faults"], (kept, system)
