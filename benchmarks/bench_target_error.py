#!/usr/bin/env python3
"""How close render.target_error's estimate is to the true error: prints figures (never
asserts).

    .venv/bin/python benchmarks/bench_target_error.py [--scenes sun,default]
        [--targets 0.1,0.05,0.03,0.02] [--paths 4] [--long 1024] [--truth-spp 2048]

For each scene of benchmarks/bench_vs_truth.py (160x120, 4x MSAA, two bounces): a
converged Mitsuba reference (scalar_rgb, `--truth-spp`), and vkenv's own long still
(`--paths` paths x `--long` passes, its own error estimated). Then a still for each
target: the passes it stopped at, its time, its estimate over all traced pixels, its
error against vkenv's long still (that one shares its first passes, so the difference
plus the long still's own error in quadrature: the noise alone, what the estimate
estimates) and against Mitsuba (noise and bias: vkenv's two bounces against the truth's
sixteen, the approximations), each the mean absolute error over the traced pixels over
the reference's mean there (`vkenv accuracy`'s measure); and the estimate over the noise
in each class (the traced pixels, each object's: a ratio over 1 is an estimate on the
safe side).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT.parent))

from bench_vs_truth import mitsuba, scenes  # noqa: E402

from vkenv import Renderer  # noqa: E402
from vkenv.accuracy.scene import relative_error  # noqa: E402
from vkenv.convergence import ALL, classes_of, object_names  # noqa: E402
from vkenv.scene import Scene  # noqa: E402


def reference(scene: Scene, spp: int) -> np.ndarray:
    from vkenv.truth import mitsuba_scene

    mi = mitsuba("scalar_rgb")
    with tempfile.TemporaryDirectory(prefix="vkenv-bench-") as tmp:
        world = mi.load_dict(mitsuba_scene(scene, Path(tmp), samples=4, max_depth=16))
        return np.array(mi.render(world, spp=spp, seed=12345), np.float64)[..., :3]


def still(scene: Scene, **settings) -> tuple[np.ndarray, object, float]:
    s = replace(scene, render=replace(scene.render, **settings))
    with Renderer(s, float_output=True) as r:
        t = time.perf_counter()
        img = np.asarray(r.render())[..., :3].astype(np.float64)
        return img, r.converged, time.perf_counter() - t


def run_scene(name: str, scene: Scene, args: argparse.Namespace) -> None:
    t = time.perf_counter()
    ref = reference(scene, args.truth_spp)
    print(f"{name}: reference scalar_rgb {args.truth_spp} spp in {time.perf_counter() - t:.1f} s")
    with Renderer(replace(scene, render=replace(scene.render, accumulate=1)),
                  float_output=True, surfaces=True) as r:  # fmt: skip
        names = object_names(scene.objects)
        classes = classes_of(r.surfaces()["object"], r.prepared.traced.traced, names)
    traced = classes[ALL]
    long, done, sec = still(scene, trace_samples=args.paths, accumulate=args.long, time_limit=1e6)
    floor = done.estimate
    print(f"  vkenv's long still {args.paths} x {args.long} in {sec:.1f} s: estimate "
          f"{floor[ALL]:.2%}, against Mitsuba {relative_error(long, ref, traced):.2%}")  # fmt: skip
    print(f"  {'target':>7s} {'passes':>6s} {'s':>6s} {'estimate':>9s} {'noise':>7s} "
          f"{'vs Mitsuba':>10s}  estimate / noise by class")  # fmt: skip
    for target in args.targets:
        img, done, sec = still(
            scene, trace_samples=args.paths, accumulate=args.most, target_error=target
        )
        # the long still shares this one's first passes: their difference and the long
        # one's own error in quadrature (only where this one is the shorter)
        noise = {
            k: math.hypot(relative_error(img, long, m), floor[k]) if done.passes < args.long
            else math.nan
            for k, m in classes.items()
        }  # fmt: skip
        ratios = ", ".join(f"{k.split(' (')[0]} {done.estimate[k] / noise[k]:.2f}"
                           for k in classes)  # fmt: skip
        print(f"  {target:7.1%} {done.passes:6d} {sec:6.1f} {done.estimate[ALL]:9.2%} "
              f"{noise[ALL]:7.2%} {relative_error(img, ref, traced):10.2%}  {ratios}",
              flush=True)  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="sun,default")
    ap.add_argument("--targets", default="0.1,0.05,0.03,0.02")
    ap.add_argument("--paths", type=int, default=4)
    ap.add_argument("--long", type=int, default=1024, help="passes of vkenv's long still")
    ap.add_argument("--most", type=int, default=1024, help="render.accumulate of the stills")
    ap.add_argument("--truth-spp", type=int, default=2048)
    args = ap.parse_args()
    args.targets = [float(x) for x in args.targets.split(",")]
    print(f"{time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    table = scenes()
    for name in args.scenes.split(","):
        run_scene(name, table[name], args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
