#!/usr/bin/env python3
"""What box projection costs: frame times of the room scene (assets/scenes/room.toml)
box-projected and read as distant, interleaved in one process (A, B, A, B, ...), with the
median of each and of the paired ratios (never asserts).

    .venv/bin/python benchmarks/bench_box.py [--frames N] [--size WxH]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv import Renderer, load_scene  # noqa: E402
from vkenv.gpu import Context  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--size", default="640x480")
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.split("x"))
    room = load_scene(ROOT / "assets" / "scenes" / "room.toml")
    room = replace(room, render=replace(room.render, width=w, height=h))
    env = replace(room.environment, box_min=None, box_max=None, capture=None)
    distant = replace(room, environment=env)
    with (
        Context() as ctx,
        Renderer(room, context=ctx) as boxed,
        Renderer(distant, context=ctx) as plain,
    ):
        for r in (boxed, plain):
            r.render()  # warm up
        times: dict[str, list[float]] = {"box-projected": [], "distant": []}
        for _ in range(a.frames):
            boxed.render()
            times["box-projected"].append(boxed.times.total_ms)
            plain.render()
            times["distant"].append(plain.times.total_ms)
    ratios = [b / p for b, p in zip(times["box-projected"], times["distant"], strict=True)]
    print(f"room scene {w}x{h}, {room.render.samples}x MSAA, {a.frames} interleaved pairs")
    for name, t in times.items():
        print(f"  {name:14s} median {statistics.median(t):7.2f} ms  min {min(t):7.2f} ms")
    print(f"  ratio box/distant: median {statistics.median(ratios):.3f}, min {min(ratios):.3f}")


if __name__ == "__main__":
    main()
