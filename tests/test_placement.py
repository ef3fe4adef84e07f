"""Where lavapipe's rasterizer threads run (vkenv/gpu/placement.py): a core each, by rule.

Checked, not timed: which threads a device pins and to what, which it leaves to the kernel
(another device's, a batch worker's single thread, a GPU's none, VKENV_PIN=0), and that
the picture is the same bytes either way.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from vkenv.gpu import placement
from vkenv.gpu.placement import rasterizers, spread_rasterizers, thread_ids

linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux threads")
cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
several = pytest.mark.skipif(cores < 2, reason="one core: nothing to spread")

PINNED = r"""
import hashlib, json, os
from dataclasses import replace
from vkenv import Renderer, default_scene
s = default_scene()
s = replace(s, render=replace(s.render, width=96, height=72, samples=1))
with Renderer(s) as r:
    pinned = r.ctx.pinned if r.ctx.info.type == "CPU" else None
    masks = {str(t): sorted(os.sched_getaffinity(t)) for t in (pinned or {})}
    digest = hashlib.sha256(r.render().tobytes()).hexdigest()
print(json.dumps({"pinned": pinned, "masks": masks, "digest": digest}))
"""


def _run(**env: str) -> dict:
    full = {k: v for k, v in os.environ.items() if k not in ("VKENV_PIN", "LP_NUM_THREADS")}
    full.update(env)
    done = subprocess.run(
        [sys.executable, "-c", PINNED], env=full, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_only_a_cpu_device_is_spread(monkeypatch):
    """A GPU's threads, and every thread with VKENV_PIN=0, keep the kernel's placement;
    nothing is asked of /proc then."""
    monkeypatch.setattr(placement, "thread_ids", lambda: pytest.fail("threads listed"))
    assert spread_rasterizers("DISCRETE_GPU", set()) == {}
    monkeypatch.setenv("VKENV_PIN", "0")
    assert spread_rasterizers("CPU", set()) == {}


def test_fewer_threads_than_cores_are_left(monkeypatch):
    """A device with fewer rasterizer threads than the process has cores (a batch
    worker's share) pins none; as many or more pins them round the cores, by number."""
    set_to = {}
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {2, 5, 7})
    monkeypatch.setattr(os, "sched_setaffinity", lambda tid, mask: set_to.update({tid: mask}))
    names = {11: "llvmpipe-1", 12: "llvmpipe-0", 13: "python", 14: "llvmpipe-x"}
    monkeypatch.setattr(placement, "_name", names.get)
    monkeypatch.setattr(placement, "thread_ids", lambda: set(names))
    monkeypatch.setattr(sys, "platform", "linux")
    assert spread_rasterizers("CPU", set()) == {}  # two threads, three cores
    names.update({15: "llvmpipe-2", 16: "llvmpipe-3"})
    assert spread_rasterizers("CPU", {16}) == {12: 2, 11: 5, 15: 7}  # 16 was there before
    assert set_to == {12: {2}, 11: {5}, 15: {7}}
    assert spread_rasterizers("CPU", set()) == {12: 2, 11: 5, 15: 7, 16: 2}


@linux
@several
def test_a_device_pins_its_own_rasterizers():
    """The device made in a fresh process pins each llvmpipe thread it started to one core
    of the process's, a different one each; with VKENV_PIN=0 none, the same bytes."""
    pinned = _run()
    if pinned["pinned"] is None:
        pytest.skip("not a CPU device")
    assert len(pinned["pinned"]) >= cores
    allowed = sorted(os.sched_getaffinity(0))
    for tid, core in pinned["pinned"].items():
        assert pinned["masks"][tid] == [core] and core in allowed
    assert len(set(pinned["pinned"].values())) == cores
    left = _run(VKENV_PIN="0")
    assert left["pinned"] == {} and left["digest"] == pinned["digest"]


@linux
@several
def test_a_worker_of_one_thread_keeps_the_kernels_placement():
    """LP_NUM_THREADS=1 (a batch worker's share of two cores): nothing pinned, same bytes."""
    one = _run(LP_NUM_THREADS="1")
    if one["pinned"] is None:
        pytest.skip("not a CPU device")
    assert one["pinned"] == {}
    assert one["digest"] == _run(LP_NUM_THREADS="1", VKENV_PIN="0")["digest"]


@linux
def test_another_devices_threads_are_not_touched():
    """A second device pins only the threads its own creation started."""
    from vkenv.gpu import Context

    with Context() as first:
        if first.info.type != "CPU":
            pytest.skip("not a CPU device")
        theirs = {tid for _, tid in rasterizers(thread_ids())}
        masks = {tid: os.sched_getaffinity(tid) for tid in theirs}
        with Context() as second:
            assert not set(second.pinned) & theirs
            assert {tid: os.sched_getaffinity(tid) for tid in theirs} == masks
