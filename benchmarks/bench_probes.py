#!/usr/bin/env python3
"""What dynamic cube maps cost: frame time and device memory of the default scene with
render.bounces = 0 (the environment only), 1, 2, 3, of three objects with one round, of
the default scene with its rough material prefiltered (each round then remakes the
knot's map's prefiltered levels), and of the room read as distant, box-projected, and with
one round of box-projected dynamic maps, interleaved in one process (never asserts).

    .venv/bin/python benchmarks/bench_probes.py [--frames N] [--probe-size N]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv import Renderer, SceneObject, default_scene, load_scene  # noqa: E402
from vkenv.accuracy.scene import prefiltered_materials  # noqa: E402
from vkenv.gpu import Context  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=7)
    ap.add_argument("--probe-size", type=int, default=128)
    a = ap.parse_args()
    d = default_scene()
    d = replace(d, render=replace(d.render, probe_size=a.probe_size))
    three = replace(
        d, objects=(*d.objects, SceneObject(shape="cube", position=(0.0, -0.2, -1.6), scale=0.5))
    )
    cases = {
        f"default, bounces {b}": replace(d, render=replace(d.render, bounces=b)) for b in range(4)
    }
    cases["three objects, bounces 1"] = replace(three, render=replace(three.render, bounces=1))
    cases["three objects, bounces 0"] = three
    pre = prefiltered_materials(d)
    cases["prefiltered, bounces 0"] = pre
    cases["prefiltered, bounces 1"] = replace(pre, render=replace(pre.render, bounces=1))
    room = load_scene(ROOT / "assets" / "scenes" / "room.toml")
    room = replace(room, render=replace(room.render, probe_size=a.probe_size))
    env = room.environment
    cases["room, distant"] = replace(
        room, environment=replace(env, box_min=None, box_max=None, capture=None)
    )
    cases["room, box-projected"] = room
    cases["room, box, bounces 1"] = replace(room, render=replace(room.render, bounces=1))
    times: dict[str, list[float]] = {k: [] for k in cases}
    memory: dict[str, int] = {}
    with Context() as ctx:
        renderers = {}
        try:
            for name, scene in cases.items():
                before = ctx.content_bytes()
                renderers[name] = Renderer(scene, context=ctx)
                memory[name] = ctx.content_bytes() - before
                renderers[name].render()  # warm up
            for _ in range(a.frames):
                for name, r in renderers.items():
                    r.render()
                    times[name].append(r.times.total_ms)
        finally:
            for r in renderers.values():
                r.close()
    bases = {"default": "default, bounces 0", "three": "three objects, bounces 0",
             "prefiltered": "prefiltered, bounces 0", "room": "room, distant"}  # fmt: skip
    print(
        f"640x480, 4x MSAA, probe faces {a.probe_size}², medians of {a.frames} interleaved frames"
    )
    print("x base: against the same scene's environment-only frame (the room: read as distant)")
    print(f"{'case':28s} {'frame ms':>9s} {'x base':>7s} {'device MiB':>11s}")
    for name in cases:
        t = statistics.median(times[name])
        base = statistics.median(times[bases[name.split(",")[0].split(" ")[0]]])
        print(f"{name:28s} {t:9.1f} {t / base:7.2f} {memory[name] / 2**20:11.2f}")


if __name__ == "__main__":
    main()
