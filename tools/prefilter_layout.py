"""Measure the prefiltered map's worst error over the roughness sweep for candidate level
layouts, and print the table the constants in vkenv/ggx.py were chosen from.

A layout is the number of levels L of the mapping and its exponent p (level k holds
roughness (k / (L - 1))^p, each level's face the cube's halved k times). For every sky and
source size, every layout renders a sphere with the `prefiltered` material (the sun split
off on the HDR skies, as the report's `prefiltered-sun`) at every roughness of the sweep,
against the same split-sum ground truth as `vkenv accuracy`; a layout's figure for a sky is
its worst relative RMSE over the sweep, and its headline is the worst over every sky.

    python tools/prefilter_layout.py                       # the committed table
    python tools/prefilter_layout.py --levels 6,8 --exponents 1.5,2 --step 0.04 -o out.csv
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv import ggx  # noqa: E402
from vkenv.accuracy.measure import (  # noqa: E402
    _rel_rmse,
    accuracy_scene,
    direction_pass,
    references,
)
from vkenv.materials import Material  # noqa: E402
from vkenv.renderer import Renderer  # noqa: E402
from vkenv.scenefile import scene_from_dict  # noqa: E402

CASES = (
    ("sky", 256),
    ("sky", 64),
    ("checker", 256),
    ("checker", 64),
    ("sky-hdr", 256),
    ("suns", 256),
)


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",") if x]


def sphere(source: str, size: int, split: bool) -> object:
    env = {"source": source, "size": size, "prefilter": "sun" if split else "fis"}
    return scene_from_dict(
        {"camera": {"eye": [0, 0.3, 3.2]}, "environment": env, "objects": [{"shape": "sphere"}]}
    )


def measure_case(source, size, layouts, sweep, image, samples, prefilter_samples, say):
    """Worst and mean relative RMSE over ``sweep`` of every layout, and its prefilter ms."""
    split = source in ("sky-hdr", "suns")
    sc = accuracy_scene(sphere(source, size, split), image)
    env = replace(sc.environment, prefilter_samples=prefilter_samples)
    sc = replace(sc, environment=env)
    with Renderer(sc, float_output=True, everything=True) as base:
        directions, mask = direction_pass(base)
        refs = references(base, directions, mask, tuple(sweep), samples, brdf=False)
    out = []
    for levels, exponent in layouts:
        ggx.PREFILTER_LEVELS, ggx.PREFILTER_EXPONENT = levels, exponent
        mat = Material(model="prefiltered", roughness=0.5)
        scene = replace(sc, objects=tuple(replace(o, material=mat) for o in sc.objects))
        errors = []
        with Renderer(scene, float_output=True, everything=True) as r:
            for ref in refs:
                r.set_materials(Material(model="prefiltered", roughness=ref.roughness))
                image_ = r.render()[..., :3].astype(np.float64)
                errors.append(_rel_rmse(image_, ref, mask))
            pre_ms = r.info.prefilter_ms
            stored = r.prefiltered.levels
        worst = int(np.argmax(errors))
        out.append(
            {
                "sky": source,
                "size": size,
                "levels": levels,
                "exponent": exponent,
                "stored": stored,
                "worst": errors[worst],
                "at": refs[worst].roughness,
                "mean": float(np.mean(errors)),
                "prefilter_ms": pre_ms,
            }
        )
        say(
            f"{source} {size}²  L={levels} p={exponent}: worst {errors[worst]:.4f} at "
            f"{refs[worst].roughness}, mean {np.mean(errors):.4f}"
        )
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--levels", default="5,6,7,8", help="level counts L")
    ap.add_argument("--exponents", default="1,1.5,2,2.5", help="mapping exponents p")
    ap.add_argument("--step", type=float, default=0.02, help="roughness step of the sweep")
    ap.add_argument("--image", type=int, default=48, help="image size (square)")
    ap.add_argument("--reference-samples", type=int, default=8192)
    ap.add_argument("--prefilter-samples", type=int, default=256)
    ap.add_argument(
        "--cases",
        default=None,
        help="SKY:SIZE,... (default: " + ",".join(f"{a}:{b}" for a, b in CASES) + ")",
    )
    ap.add_argument("-o", "--output", default=None, help="CSV of every measurement")
    args = ap.parse_args()
    levels = [int(x) for x in _floats(args.levels)]
    layouts = [(n, p) for n in levels for p in _floats(args.exponents)]
    n = round(1 / args.step)
    sweep = sorted({round(args.step * i, 6) for i in range(1, n + 1)})
    cases_run = CASES
    if args.cases:
        cases_run = tuple((c.split(":")[0], int(c.split(":")[1])) for c in args.cases.split(","))
    t0 = time.perf_counter()
    rows = []
    for source, size in cases_run:
        rows += measure_case(
            source,
            size,
            layouts,
            sweep,
            args.image,
            args.reference_samples,
            args.prefilter_samples,
            lambda m: print(m, flush=True),
        )
    if args.output:
        with open(args.output, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    cases = [f"{s} {z}²" for s, z in cases_run]
    print(
        f"\nworst relative RMSE over {len(sweep)} roughness values, step {args.step} "
        f"({time.perf_counter() - t0:.0f} s)\n"
    )
    print("| L | p | " + " | ".join(cases) + " | worst |")
    print("|---" * (len(cases) + 3) + "|")
    for lv, p in layouts:
        mine = [r for r in rows if (r["levels"], r["exponent"]) == (lv, p)]
        cells = [f"{r['worst'] * 100:.1f}% ({r['at']})" for r in mine]
        print(
            f"| {lv} | {p} | "
            + " | ".join(cells)
            + f" | {max(r['worst'] for r in mine) * 100:.1f}% |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
