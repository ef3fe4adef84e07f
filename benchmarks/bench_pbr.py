#!/usr/bin/env python3
"""What the glTF material (pbr) costs against the prefiltered model it grows from
(docs/pbr.md): frames interleaved (A, B, A, B ...) so each pair's ratio comes from one
moment of the machine's load.

1. the default scene with both objects prefiltered (gold, roughness 0.25) against both pbr
   (gold metal, roughness 0.25), in the sky and in the studio (bright sources split off
   and added per pixel: environment.prefilter = sun);
2. the shipped glTF scene (assets/scenes/gltf.toml: four textured parts) with its materials
   against the same parts all prefiltered;
3. what a pbr renderer's build adds: the split-sum table (once a process) and the
   irradiance cube (every environment), timed on the host.

    .venv/bin/python benchmarks/bench_pbr.py [--pairs 9] [--size 640x480]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench_traced import pairs  # noqa: E402

from vkenv import default_scene, load_scene  # noqa: E402
from vkenv.gpu import Context  # noqa: E402
from vkenv.materials import KR_PRESETS, Material  # noqa: E402
from vkenv.scene import Scene  # noqa: E402


def with_materials(scene: Scene, materials: list[Material]) -> Scene:
    objs = tuple(replace(o, material=m) for o, m in zip(scene.objects, materials, strict=True))
    return replace(scene, objects=objs)


def flat_material(m: Material) -> Material:
    """The prefiltered model with a pbr material's colour and roughness."""
    return Material(model="prefiltered", kr=m.base_colour, roughness=m.roughness)


def row(ctx, label: str, a: Scene, b: Scene, n: int) -> None:
    ta, tb = pairs(ctx, a, b, n)
    q = [y / x for x, y in zip(ta, tb, strict=True)]
    print(
        f"| {label} | {statistics.median(ta):.1f}, {min(ta):.1f} ms | "
        f"{statistics.median(tb):.1f}, {min(tb):.1f} ms | "
        f"{statistics.median(q):.2f}, {min(q):.2f} |"
    )


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--pairs", type=int, default=9)
    p.add_argument("--size", default="640x480")
    args = p.parse_args()
    w, h = (int(x) for x in args.size.split("x"))
    gold = KR_PRESETS["gold"]
    pre = Material(model="prefiltered", kr=gold, roughness=0.25)
    pbr = Material(model="pbr", base_colour=gold, metallic=1.0, roughness=0.25)
    with Context() as ctx:
        print(f"{ctx.info.name}, {w}x{h}, {args.pairs} pairs")
        print("| scene | prefiltered (median, min) | pbr (median, min) | ratio (median, min) |")
        print("|---|---|---|---|")
        d = default_scene()
        d = replace(d, render=replace(d.render, width=w, height=h))
        for env, split in (("sky", "fis"), ("studio", "sun")):
            s = replace(d, environment=replace(d.environment, source=env, prefilter=split))
            a, b = (with_materials(s, [m, m]) for m in (pre, pbr))
            row(ctx, f"default scene, {env} (prefilter {split})", a, b, args.pairs)
        g = load_scene(ROOT / "assets" / "scenes" / "gltf.toml")
        g = replace(g, render=replace(g.render, width=w, height=h))
        flat = with_materials(g, [flat_material(o.material) for o in g.objects])
        row(ctx, "glTF scene (4 textured parts)", flat, g, args.pairs)
    from vkenv.environment import generate_faces
    from vkenv.pbr import irradiance_cube, split_sum_table

    t0 = time.perf_counter()
    split_sum_table.__wrapped__()
    t1 = time.perf_counter()
    faces = generate_faces("studio", 256).faces[..., :3].astype("float64")
    t2 = time.perf_counter()
    irradiance_cube(faces)
    t3 = time.perf_counter()
    print(
        f"\nsplit-sum table 32x32, 1024 samples: {1e3 * (t1 - t0):.0f} ms (once a process); "
        f"irradiance cube 32² from a 256² studio: {1e3 * (t3 - t2):.0f} ms (each renderer)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
