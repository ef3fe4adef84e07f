#!/usr/bin/env python3
"""Batch throughput: one sweep (the default scene, an orbit of N frames) rendered into a
fresh folder by the local pool with 1 and 2 worker processes and by Ray (a local cluster
started in this process: `--ray local`), repeated and interleaved; frames a second
including each run's start (processes, devices, renderers), the median of the repeats.
Never asserts.

    .venv/bin/python benchmarks/bench_batch.py [--frames 24] [--repeats 2] [--size 640x480]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv.batch import run, sweep_from_dict  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--no-ray", action="store_true", help="the local pool only")
    a = ap.parse_args()
    w, h = map(int, a.size.split("x"))
    with tempfile.TemporaryDirectory() as tmp:
        sweep = sweep_from_dict({"cameras": {"orbit": a.frames}}, "bench", Path(tmp))
        sweep = replace(
            sweep,
            scenes=tuple(
                replace(s, render=replace(s.render, width=w, height=h)) for s in sweep.scenes
            ),
        )
        ways = {"pool, 1 worker": {"workers": 1}, "pool, 2 workers": {"workers": 2}}
        if not a.no_ray:
            ways["ray, local cluster"] = {"ray_address": "local"}
        fps: dict[str, list[float]] = {k: [] for k in ways}
        for rep in range(a.repeats):
            for k, (name, kw) in enumerate(ways.items()):
                folder = Path(tmp) / f"{rep}-{k}"
                t0 = time.perf_counter()
                summary = run(sweep, folder, **kw)
                fps[name].append(summary["rendered"] / (time.perf_counter() - t0))
    scene_size = f"{sweep.scenes[0].render.width}x{sweep.scenes[0].render.height}"
    print(
        f"batch of the default scene, {a.frames} frames {scene_size}, {a.repeats} interleaved "
        f"repeats, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, load "
        f"{os.getloadavg()[0]:.2f}"
    )
    print(f"{'way':22s} {'frames/s':>9s}")
    for name, v in fps.items():
        print(f"{name:22s} {statistics.median(v):9.2f}")


if __name__ == "__main__":
    main()
