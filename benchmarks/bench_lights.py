#!/usr/bin/env python3
"""Frame time of the prefiltered map with the bright sources per pixel against the plain
prefiltered map, on the HDR skies (sky-hdr, suns, and the studio whose softboxes stay in
the prefiltered map), interleaved in one process.

    .venv/bin/python benchmarks/bench_lights.py [--repeat 7] [--size 64]

For each sky and roughness both renderers (same scene, same cube; ``prefilter = "sun"``
or ``"fis"``) render one frame in turn, ``repeat`` times, after two untimed frames; the
figures are the medians and their ratio, measured side by side so that a load on the
shared machine moves both. The sphere fills the picture as in the accuracy report.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv import Material, Renderer, scene_from_dict  # noqa: E402
from vkenv.gpu import Context  # noqa: E402

ROUGHNESS = (0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.8, 1.0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--size", type=int, default=64, help="image size (square)")
    ap.add_argument("--skies", default="sky-hdr,suns,studio")
    args = ap.parse_args()
    print(
        f"| sky | roughness | plain ms | per-pixel sources ms | ratio |  ({args.size}², "
        f"median of {args.repeat})"
    )
    print("|---|---|---|---|---|")
    with Context() as ctx:
        for sky in args.skies.split(","):
            base = scene_from_dict(
                {
                    "camera": {"eye": [0, 0.3, 3.2]},
                    "environment": {"source": sky, "background": False},
                    "render": {"width": args.size, "height": args.size, "samples": 1},
                    "objects": [{"shape": "sphere", "material": {"model": "prefiltered"}}],
                }
            )
            pair = []
            for mode in ("fis", "sun"):
                env = replace(base.environment, prefilter=mode, prefilter_samples=64)
                pair.append(Renderer(replace(base, environment=env), context=ctx, everything=True))
            try:
                totals = [[], []]
                for rough in ROUGHNESS:
                    for r in pair:
                        r.set_materials(Material(model="prefiltered", roughness=rough))
                        r.render()
                        r.render()
                    times = [[], []]
                    for _ in range(args.repeat):
                        for i, r in enumerate(pair):
                            r.render()
                            times[i].append(r.times.total_ms)
                    a, b = (statistics.median(t) for t in times)
                    totals[0].append(a)
                    totals[1].append(b)
                    print(f"| {sky} | {rough:g} | {a:.2f} | {b:.2f} | {b / a:.2f} |", flush=True)
                a, b = (statistics.median(t) for t in totals)
                print(f"| {sky} | median over the sweep | {a:.2f} | {b:.2f} | {b / a:.2f} |")
            finally:
                for r in pair:
                    r.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
