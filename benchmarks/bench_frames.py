#!/usr/bin/env python3
"""Many frames: a turntable of the default scene as numbered PNGs, as shipped (frames
encoded by worker threads while the next render, PNG level 1, one flush for the set)
against rendering alone and against what shipped before (each frame encoded by Pillow at
its level 6 and fsynced before the next renders), at 1x and 4x MSAA. The three are
interleaved (A, B, C, A, B, C ...) in one process; medians of the repeats and the median
of the paired ratios. Never asserts.

    .venv/bin/python benchmarks/bench_frames.py [--frames 36] [--repeats 3] [--size 640x480]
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

from vkenv import Renderer, default_scene  # noqa: E402
from vkenv.cli.render import _turntable  # noqa: E402
from vkenv.gpu import Context  # noqa: E402
from vkenv.images import OutputSet  # noqa: E402


def render_only(r: Renderer, folder: Path, n: int) -> None:
    for _ in r.turntable(n):
        pass


def shipped(r: Renderer, folder: Path, n: int) -> None:
    args = argparse.Namespace(durability="set", png_level=1, spin=False, fps=24.0)
    _turntable(r, folder / "t.png", n, args)


def before(r: Renderer, folder: Path, n: int) -> None:
    """What shipped before: Pillow's encoder at its level 6, each file fsynced, in turn."""
    from PIL import Image

    def save(img):
        a = img[..., :3] if (img[..., 3] == 255).all() else img
        return lambda p: Image.fromarray(a).save(p, format="PNG", compress_level=6)

    with OutputSet("file") as out:
        for i, img in enumerate(r.turntable(n)):
            out.write(folder / f"s_{i:04d}.png", save(img))


WAYS = {"render only": render_only, "shipped": shipped, "before (Pillow 6, fsync each)": before}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=36)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--size", default="640x480")
    a = ap.parse_args()
    w, h = map(int, a.size.split("x"))
    print(
        f"turntable of the default scene, {a.frames} frames {w}x{h}, {a.repeats} interleaved "
        f"repeats, {time.strftime('%Y-%m-%d')}, load {os.getloadavg()[0]:.2f}, "
        f"{os.cpu_count()} cores"
    )
    print(f"{'samples':>7s} {'way':28s} {'frames/s':>9s} {'x render only':>14s}")
    with Context() as ctx, tempfile.TemporaryDirectory(dir=ROOT) as tmp:
        for samples in (1, 4):
            d = default_scene()
            scene = replace(d, render=replace(d.render, width=w, height=h, samples=samples))
            fps: dict[str, list[float]] = {k: [] for k in WAYS}
            with Renderer(scene, context=ctx) as r:
                r.render()
                for rep in range(a.repeats):
                    for name, way in WAYS.items():
                        folder = Path(tmp) / f"{samples}-{rep}-{name[:4]}"
                        folder.mkdir()
                        t0 = time.perf_counter()
                        way(r, folder, a.frames)
                        fps[name].append(a.frames / (time.perf_counter() - t0))
            base = fps["render only"]
            for name in WAYS:
                ratios = [x / b for x, b in zip(fps[name], base, strict=True)]
                print(
                    f"{samples:>7d} {name:28s} {statistics.median(fps[name]):9.1f} "
                    f"{statistics.median(ratios):14.2f}"
                )


if __name__ == "__main__":
    main()
