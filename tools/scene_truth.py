#!/usr/bin/env python3
"""How wrong is the lecture's picture of a whole scene: vkenv's render against Mitsuba 3's
path-traced truth (vkenv.truth), overall and on the pixels where the lecture's two
assumptions fail — an object whose reflected ray hits another object, or itself.

    .venv/bin/python tools/scene_truth.py [scene.toml] [--size 320x240] [--paths 256]
                                          [-o docs/scene-truth]

Writes <output>.png (vkenv | path traced | |difference| with the masked pixels outlined)
and prints the table docs/accuracy.md quotes. The mask comes from the scene itself: each
covered pixel's surface point (from the depth AOV) and reflected direction (the direction
AOV) are traced against the scene's meshes by Mitsuba's ray caster.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv import Renderer, default_scene, load_scene  # noqa: E402
from vkenv.accuracy.scene import masks, relative_error, seen_objects  # noqa: E402
from vkenv.colour import to_srgb8  # noqa: E402
from vkenv.images import write_png  # noqa: E402
from vkenv.truth import path_trace  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene", nargs="?")
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--paths", type=int, default=256, help="path-traced samples a pixel")
    ap.add_argument("-o", "--output", default="docs/scene-truth")
    args = ap.parse_args()
    scene = load_scene(args.scene) if args.scene else default_scene()
    w, h = (int(v) for v in args.size.split("x"))
    scene = replace(scene, render=replace(scene.render, width=w, height=h, samples=1))
    t0 = time.perf_counter()
    with Renderer(scene, float_output=True) as r:
        t1 = time.perf_counter()
        vk = r.render()[..., :3]
        frame_ms = (time.perf_counter() - t1) * 1e3
        shown, hit = seen_objects(scene, r)
    t2 = time.perf_counter()
    truth = path_trace(scene, samples=args.paths, max_depth=16)
    t3 = time.perf_counter()
    m = masks(shown, hit)
    covered, other, own = m["all"], m["other"], m["self"]
    rel = np.abs(vk - truth).sum(-1) / np.maximum(truth.sum(-1), 1e-6)

    def share(mask: np.ndarray) -> str:
        e = relative_error(vk, truth, mask)
        return "–" if e != e else f"{100 * e:.1f}%"

    print(
        f"scene {scene.name} {w}x{h}: vkenv frame {frame_ms:.1f} ms, "
        f"path traced {t3 - t2:.0f} s ({args.paths} paths a pixel, max depth 16)"
    )
    print(
        "| pixels | share of the picture | mean relative error (sum |vkenv - truth| / sum truth) |"
    )
    print("|---|---|---|")
    for name, key in (
        ("all covered", "all"),
        ("reflecting another object", "other"),
        ("reflecting itself", "self"),
        ("reflecting only the environment", "environment"),
    ):
        print(f"| {name} | {100 * m[key].mean():.1f}% | {share(m[key])} |")
    heat = np.clip(rel / 0.5, 0, 1)
    diff = np.stack([heat, heat * 0.6, 1 - heat], -1) * covered[..., None]
    edge = (other | own) & ~np.roll(other | own, 1, 0)
    diff[edge] = [1, 1, 1]
    out = Path(args.output).with_suffix(".png")
    pictures = [to_srgb8(vk)[..., :3], to_srgb8(truth)[..., :3], (diff * 255).astype(np.uint8)]
    write_png(out, np.concatenate(pictures, axis=1))
    print(f"wrote {out} ({t3 - t0:.0f} s in all)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
