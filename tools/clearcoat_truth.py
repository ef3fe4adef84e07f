#!/usr/bin/env python3
"""The clearcoat model against its truth (the ``truth`` extra): a red dielectric (roughness
0.6) and a gold metal (0.5) sphere alone in an environment, without a coat and under coats
of several strengths and roughnesses. Prints the tables docs/pbr.md quotes, with the date
and the machine:

- ``--truth-brdf principled``: Mitsuba's principled clearcoat (Disney's) as the truth; for
  each, the error of the whole sphere and of the light the coat adds (coated minus
  uncoated, vkenv's split-sum raster against the path tracer), beside the path tracer's
  own noise (a second seed);
- ``--truth-brdf own``: the coat's own layering (`vkenv.truth_pbr.own_bsdf`, exactly what
  traced rays shade with) as the truth; for each, the split-sum raster's error, the traced
  picture's (64 paths x 16 passes, two bounces) error and bias, and the truth's noise.
  Run it with ``VKENV_TRUTH_VARIANT=llvm_ad_rgb``: the plugin is 100x faster there.

    .venv/bin/python tools/clearcoat_truth.py [--env studio] [--paths 512]
        [--truth-brdf principled|own]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from vkenv import Renderer
from vkenv.accuracy.pbr import SUPERSAMPLE, _render_traced, sphere_scene
from vkenv.gpu import Context
from vkenv.materials import KR_PRESETS, Material
from vkenv.truth import path_trace

SURFACES = (("red dielectric, roughness 0.6", 0.0, (0.7, 0.05, 0.04), 0.6),
            ("gold metal, roughness 0.5", 1.0, KR_PRESETS["gold"], 0.5))  # fmt: skip
COATS = ((1.0, 0.0), (1.0, 0.2), (1.0, 0.3), (0.5, 0.1))


def pictures(ctx, env, base, metallic, rough, coat, paths, seed=0, brdf="principled"):
    f, rc = coat
    scene = sphere_scene(env, metallic, base, rough, 48)
    m = Material(model="clearcoat", base_colour=base, metallic=metallic, roughness=rough,
                 clearcoat=f, clearcoat_roughness=rc, multiscatter=False)  # fmt: skip
    scene = replace(scene, objects=(replace(scene.objects[0], material=m),))
    truth = path_trace(scene, samples=paths, max_depth=2, seed=seed, brdf=brdf)
    truth = truth.astype(np.float64)
    s = replace(scene, render=replace(scene.render, supersample=SUPERSAMPLE))
    with Renderer(s, context=ctx, float_output=True) as r:
        return r.render()[..., :3].astype(np.float64), truth


def rel(a, b):
    return float(np.abs(a - b).sum() / max(np.abs(b).sum(), 1e-30))


def own_table(ctx, env: str, paths: int) -> None:
    """The ``--truth-brdf own`` table (the module docstring)."""
    print("| surface | coat | roughness | split-sum error | traced error | traced bias | "
          "truth's noise |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for name, metallic, base, rough in SURFACES:
        for coat in ((0.0, 0.0), *COATS):
            v, t = pictures(ctx, env, base, metallic, rough, coat, paths, brdf="own")
            _, tb = pictures(ctx, env, base, metallic, rough, coat, paths, 1, brdf="own")
            f, rc = coat
            m = Material(model="clearcoat", base_colour=base, metallic=metallic,
                         roughness=rough, clearcoat=f, clearcoat_roughness=rc,
                         multiscatter=False)  # fmt: skip
            scene = sphere_scene(env, metallic, base, rough, 48)
            scene = replace(scene, objects=(replace(scene.objects[0], material=m),))
            traced, _ = _render_traced(scene, ctx)
            mask = t.sum(-1) > 0
            bias = float((traced - t)[mask].sum() / t[mask].sum())
            print(f"| {name} | {f:g} | {rc:g} | {100 * rel(v[mask], t[mask]):.1f} % | "
                  f"{100 * rel(traced[mask], t[mask]):.1f} % | {100 * bias:+.1f} % | "
                  f"{100 * rel(tb[mask], t[mask]):.1f} % |", flush=True)  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="studio")
    ap.add_argument("--paths", type=int, default=512)
    ap.add_argument("--truth-brdf", choices=("principled", "own"), default="principled")
    args = ap.parse_args()
    print(f"{datetime.date.today()}, {platform.machine()}, {os.cpu_count()} cores, "
          f"env {args.env}, {args.paths} paths a pixel, truth {args.truth_brdf}")  # fmt: skip
    if args.truth_brdf == "own":
        with Context() as ctx:
            own_table(ctx, args.env, args.paths)
        return 0
    print(
        "| surface | coat | roughness | sphere's error | base alone | coat's light: mean "
        "vkenv / truth | its error per pixel | truth's noise |"
    )
    print("|---|---|---|---|---|---|---|---|")
    with Context() as ctx:
        for name, metallic, base, rough in SURFACES:
            v0, t0 = pictures(ctx, args.env, base, metallic, rough, (0.0, 0.0), args.paths)
            _, t0b = pictures(ctx, args.env, base, metallic, rough, (0.0, 0.0), args.paths, 1)
            mask = t0.sum(-1) > 0
            for coat in COATS:
                v, t = pictures(ctx, args.env, base, metallic, rough, coat, args.paths)
                _, tb = pictures(ctx, args.env, base, metallic, rough, coat, args.paths, 1)
                dv, dt, dtb = (v - v0)[mask], (t - t0)[mask], (tb - t0b)[mask]
                print(f"| {name} | {coat[0]:g} | {coat[1]:g} | {100 * rel(v[mask], t[mask]):.1f} % "
                      f"| {100 * rel(v0[mask], t0[mask]):.1f} % | {dv.mean():.3f} / "
                      f"{dt.mean():.3f} | {100 * rel(dv, dt):.0f} % | "
                      f"{100 * rel(dtb, dt):.0f} % |", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
