#!/usr/bin/env python3
"""Planned against everything-on: device memory and time, on the default and test scenes.

    .venv/bin/python benchmarks/bench_plan.py [--repeat N] [--markdown docs/plan.md]

Memory is what the renderer's allocations grew by (the driver's sizes); build is the
renderer's construction (cube, mip chain, prefilter, pipelines), three of each interleaved;
frame is the median of N frames after two untimed ones, the planned and everything-on
renderers drawing alternate frames, with the median of the paired ratios. ``--markdown
FILE`` replaces the table in FILE (the rest of it kept).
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


def build(ctx, scene, everything: bool) -> tuple[Renderer, int, float]:
    before = ctx.allocated_bytes()
    t0 = time.perf_counter()
    r = Renderer(scene, context=ctx, everything=everything)
    return r, ctx.allocated_bytes() - before, (time.perf_counter() - t0) * 1e3


def measure(ctx, scene, frames: int) -> tuple[list, list, list, list]:
    """Planned and everything-on, interleaved: three builds of each in turn (memory, build
    ms), then both renderers side by side drawing alternate frames (frame ms each)."""
    mem, builds = {False: [], True: []}, {False: [], True: []}
    for _ in range(3):
        for everything in (False, True):
            r, m, b = build(ctx, scene, everything)
            r.close()
            mem[everything].append(m)
            builds[everything].append(b)
    planned, full = build(ctx, scene, False)[0], build(ctx, scene, True)[0]
    try:
        for r in (planned, full):
            r.render()
            r.render()
        frames_ms = {False: [], True: []}
        for _ in range(frames):
            for everything, r in ((False, planned), (True, full)):
                r.render()
                frames_ms[everything].append(r.times.total_ms)
    finally:
        planned.close()
        full.close()
    return mem, builds, frames_ms


def replace_table(path: Path, table: str) -> None:
    """Put ``table`` in ``path`` in place of the Markdown table whose header starts with
    the same two column names (the rest of the file kept), or write it to a new file."""
    if not path.is_file():
        path.write_text(table)
        return
    lines = path.read_text().splitlines(keepends=True)
    key = "|".join(table.splitlines()[0].split("|")[:3])  # its first two column names
    start = next(i for i, line in enumerate(lines) if line.startswith(key))
    end = start
    while end < len(lines) and lines[end].startswith("|"):
        end += 1
    path.write_text("".join(lines[:start]) + table + "".join(lines[end:]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (median)")
    ap.add_argument("--markdown", help="also write the table to this Markdown file")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp, Context() as ctx:
        for name, scene in scenes(Path(tmp)):
            mem, builds, frames = measure(ctx, scene, args.repeat)
            pm, em = (statistics.median(mem[e]) for e in (False, True))
            pb, eb = (statistics.median(builds[e]) for e in (False, True))
            pf, ef = (statistics.median(frames[e]) for e in (False, True))
            ratio = statistics.median(
                [a / b for a, b in zip(frames[False], frames[True], strict=True)]
            )
            rows.append((name, pm, em, pb, eb, pf, ef, ratio))
            print(
                f"{name:40s} memory {pm / 2**20:7.2f} / {em / 2**20:7.2f} MiB  "
                f"build {pb:7.1f} / {eb:7.1f} ms  frame {pf:6.2f} / {ef:6.2f} ms, "
                f"paired ratio {ratio:.2f} (planned / everything on)"
            )
    if args.markdown:
        lines = [
            "| scene | memory planned | everything on | build planned | everything on |"
            " frame planned | everything on | frame ratio |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for name, pm, em, pb, eb, pf, ef, ratio in rows:
            lines.append(
                f"| {name} | {pm / 2**20:.2f} MiB | {em / 2**20:.2f} MiB | "
                f"{pb:.0f} ms | {eb:.0f} ms | {pf:.2f} ms | {ef:.2f} ms | {ratio:.2f} |"
            )
        replace_table(Path(args.markdown), "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
