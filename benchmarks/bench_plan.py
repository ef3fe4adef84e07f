#!/usr/bin/env python3
"""Planned against everything-on: device memory and time, on the default and test scenes.

    .venv/bin/python benchmarks/bench_plan.py [--repeat N] [--markdown docs/plan.md]

Memory is what the renderer's live buffers and images hold (allocation sizes); build is
the renderer's construction (cube, mip chain, prefilter, pipelines); frame is the median
of N frames after two untimed ones. Medians of several runs on a shared 2-core machine.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv import Renderer, default_scene, load_scene, scene_from_dict  # noqa: E402
from vkenv.gpu import Context  # noqa: E402
from vkenv.images import write_png  # noqa: E402


def scenes(tmp: Path) -> list[tuple[str, object]]:
    rng = np.random.default_rng(0)
    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        write_png(tmp / f"{name}.png", rng.integers(0, 256, (1024, 1024, 3), np.uint8))
    base = {"camera": {"eye": [0, 0.3, 3.2]}, "render": {"width": 512, "height": 512, "samples": 1}}
    acc = load_scene(ROOT / "assets" / "scenes" / "accuracy.toml")
    return [
        ("default scene (640x480, MSAA 4x)", default_scene()),
        (
            "lecture sphere 512² (mirror, no skybox)",
            scene_from_dict(
                {**base, "environment": {"background": False}, "objects": [{"segments": 128}]}
            ),
        ),
        (
            "fixed blur lod 3, one sphere",
            scene_from_dict({**base, "objects": [{"material": {"model": "lod", "lod": 3}}]}),
        ),
        ("flat mirror cube", scene_from_dict({**base, "objects": [{"shape": "cube"}]})),
        (
            "prefiltered sphere, roughness 0.5",
            scene_from_dict(
                {**base, "objects": [{"material": {"model": "prefiltered", "roughness": 0.5}}]}
            ),
        ),
        (
            "1024² noise faces, 512² image",
            scene_from_dict(
                {**base, "environment": {"source": str(tmp / "{face}.png")}, "objects": [{}]}
            ),
        ),
        (
            "accuracy scene (128², float)",
            replace(acc, render=replace(acc.render, width=128, height=128, samples=1)),
        ),
    ]


def measure(ctx, scene, everything: bool, frames: int) -> tuple[int, float, float]:
    t0 = time.perf_counter()
    with Renderer(scene, context=ctx, everything=everything) as r:
        build = (time.perf_counter() - t0) * 1e3
        memory = ctx.allocated_bytes()
        r.render()
        r.render()
        times = []
        for _ in range(frames):
            r.render()
            times.append(r.times.total_ms)
    return memory, build, statistics.median(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (median)")
    ap.add_argument("--markdown", help="also write the table to this Markdown file")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp, Context() as ctx:
        for name, scene in scenes(Path(tmp)):
            figs = {}
            for everything in (False, True):
                runs = [measure(ctx, scene, everything, args.repeat) for _ in range(3)]
                figs[everything] = [statistics.median(x) for x in zip(*runs, strict=True)]
            (pm, pb, pf), (em, eb, ef) = figs[False], figs[True]
            rows.append((name, pm, em, pb, eb, pf, ef))
            print(
                f"{name:40s} memory {pm / 2**20:7.2f} / {em / 2**20:7.2f} MiB  "
                f"build {pb:7.1f} / {eb:7.1f} ms  frame {pf:6.2f} / {ef:6.2f} ms "
                "(planned / everything on)"
            )
    if args.markdown:
        lines = [
            "| scene | memory planned | everything on | build planned | everything on |"
            " frame planned | everything on |",
            "|---|---|---|---|---|---|---|",
        ]
        for name, pm, em, pb, eb, pf, ef in rows:
            lines.append(
                f"| {name} | {pm / 2**20:.2f} MiB | {em / 2**20:.2f} MiB | "
                f"{pb:.0f} ms | {eb:.0f} ms | {pf:.2f} ms | {ef:.2f} ms |"
            )
        Path(args.markdown).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
