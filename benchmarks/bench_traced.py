#!/usr/bin/env python3
"""What traced reflections cost (docs/traced.md):

1. the default scene traced against its environment-only frame, by each traversal, its
   paths started from the surfaces by a compute pass (render.trace_stage = compute) and
   by the fragment stage, frames interleaved (A, B, C, A, B, C ...) so each triple's
   ratios come from one moment of the machine's load;
2. rays a second and the structures' build times as triangles grow (16 k to 1 M): a
   mirror torus that sees itself, traced at one bounce (a mirror: one ray a covered
   pixel), its frame less its environment-only frame.

    .venv/bin/python benchmarks/bench_traced.py [--pairs 9] [--size 320x240] [--only ratio]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from vkenv import Renderer, default_scene
from vkenv.gpu import Context
from vkenv.materials import Material
from vkenv.scene import Camera, RenderSettings, Scene, SceneObject


def interleaved(ctx, scenes: list[Scene], n: int) -> list[list[float]]:
    """``n`` frame times (ms) of each scene's renderer, built side by side, their frames
    interleaved (A, B, C, A, B, C ...)."""
    renderers = [Renderer(s, context=ctx) for s in scenes]
    try:
        for r in renderers:
            r.render()
        times: list[list[float]] = [[] for _ in scenes]
        for _ in range(n):
            for r, t in zip(renderers, times, strict=True):
                r.render()
                t.append(r.times.total_ms)
        return times
    finally:
        for r in renderers:
            r.close()


def ratio_rows(ctx, n: int, size: tuple[int, int] | None) -> None:
    sc = default_scene()
    if size:
        sc = replace(sc, render=replace(sc.render, width=size[0], height=size[1]))
    r = sc.render
    print(f"default scene {r.width}x{r.height}, {n} triples (environment only, traced from")
    print("the surfaces by a compute pass, traced by the fragment stage), interleaved")
    print(
        "| traced | environment only | compute: ms, ratio | fragment: ms, ratio "
        "| fragment / compute |"
    )
    print("|---|---|---|---|---|")
    kinds = ("ray-query", "bvh") if ctx.info.ray_query else ("bvh",)
    rows = [(kind, b, k, r.samples) for kind in kinds for b, k in ((1, 1), (2, 1), (1, 4))]
    rows += [(kind, 1, 1, 1) for kind in kinds if r.samples > 1]  # without MSAA
    med = statistics.median
    for kind, bounces, samples, msaa in rows:
        plain = replace(sc, render=replace(r, samples=msaa))
        traced = {"reflections": "traced", "bounces": bounces, "trace_samples": samples}
        stages = [
            replace(plain, render=replace(plain.render, traversal=kind, trace_stage=st, **traced))
            for st in ("compute", "fragment")
        ]
        env, comp, frag = interleaved(ctx, [plain, *stages], n)
        qc = [c / e for e, c in zip(env, comp, strict=True)]
        qf = [f / e for e, f in zip(env, frag, strict=True)]
        qq = [f / c for c, f in zip(comp, frag, strict=True)]
        print(
            f"| {kind}, {bounces} bounce(s), {samples} path(s), {msaa}x MSAA | "
            f"{med(env):.1f} ms | {med(comp):.1f} ms, {med(qc):.2f} (min {min(qc):.2f}) | "
            f"{med(frag):.1f} ms, {med(qf):.2f} (min {min(qf):.2f}) | "
            f"{med(qq):.2f} (min {min(qq):.2f}) |"
        )


def torus(segments: int, **render) -> Scene:
    return Scene(
        camera=Camera(eye=(0.0, 1.6, 2.6), target=(0.0, 0.0, 0.0)),
        objects=(
            SceneObject(
                shape="torus",
                segments=segments,
                rotation=(20.0, 0.0, 0.0),
                material=Material(model="mirror", kr="silver"),
            ),
        ),
        render=RenderSettings(width=320, height=240, **render),
    )


def growth_rows(ctx, n: int) -> None:
    print(f"\nmirror torus 320x240, 1 bounce, {n} frames each (medians)")
    print("| triangles | traversal | build ms | frame ms | env-only ms | rays | rays a second |")
    print("|---|---|---|---|---|---|---|")
    kinds = ("ray-query", "bvh") if ctx.info.ray_query else ("bvh",)
    for segments in (128, 320, 1024):
        plain = torus(segments)
        with Renderer(plain, context=ctx, float_output=True) as r:
            shown = int((r.aovs(("object",))["object"] >= 0).sum())
        with Renderer(plain, context=ctx) as r:
            r.render()
            env = statistics.median(_times(r, n))
        for kind in kinds:
            t = torus(segments, reflections="traced", bounces=1, traversal=kind)
            with Renderer(t, context=ctx) as r:
                built = r.info.trace_build_ms
                tris = r.prepared.trace.triangle_count
                r.render()
                ms = statistics.median(_times(r, n))
            rate = shown / max(ms - env, 1e-3) * 1e3
            print(
                f"| {tris} | {kind} | {built:.1f} | {ms:.1f} | {env:.1f} | {shown} | "
                f"{rate / 1e6:.2f} M |"
            )


def _times(r: Renderer, n: int) -> list[float]:
    out = []
    for _ in range(n):
        r.render()
        out.append(r.times.total_ms)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=9)
    ap.add_argument("--only", choices=("ratio", "growth"), help="one of the two tables")
    ap.add_argument("--size", help="WxH of the default scene (default: the scene's 640x480)")
    ap.add_argument("--device")
    args = ap.parse_args()
    size = tuple(int(v) for v in args.size.split("x")) if args.size else None
    with Context(args.device) as ctx:
        print(f"{ctx.info.name}, {ctx.info.driver}")
        if args.only != "growth":
            ratio_rows(ctx, args.pairs, size)
        if args.only != "ratio":
            growth_rows(ctx, max(3, args.pairs // 3))
    return 0


if __name__ == "__main__":
    sys.exit(main())
