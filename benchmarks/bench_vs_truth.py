#!/usr/bin/env python3
"""vkenv's traced picture against Mitsuba 3 at equal error: prints figures (never asserts).

    .venv/bin/python benchmarks/bench_vs_truth.py [--scenes sun,default,room,gltf] [--repeat N]
        [--modes lobe,mis,mis-oidn,mis-fragment] [--variant llvm_ad_rgb]

For each scene both renderers run in this process on the same CPU, one setting after
another: a converged reference (Mitsuba, `--truth-spp` paths a pixel, another seed), then
each setting's picture timed `--repeat` times (the median; fewer where its frames pass
20 s) and its error against the reference (mean absolute error over the objects' pixels
over the reference's mean there): vkenv traced with the lobe's draws alone
(render.light_sampling = lobe) and with the environment's light drawn too (mis), its paths
started from the surfaces by the compute pass (render.trace_stage = compute; mis-fragment:
by the fragment stage, the way before; mis-oidn: mis, then Intel Open Image Denoise on
the picture with the raster's albedo and normals, `vkenv.denoise`, its guides and its
work inside the time: biased, never an accuracy table's row), at
paths x passes from 4 x 1 to 64 x 16; Mitsuba's path tracer (`--variant`: llvm_ad_rgb,
its fastest CPU variant, by default: it needs LLVM >= 16, Debian's libllvm19, which
tools/install.sh --all installs and this script finds for Dr.Jit; scalar_rgb is the
project's truth, many times slower) at 4 to 1024 samples a pixel, its image read back
each time (its render is lazy; the variant's first render, its compiling, is not timed). Each
row also counts the pixels over 5x the reference. Then, for every error from 20% down to
2% that both curves reach, vkenv's speed-up at equal error (times interpolated in log-log
along each curve; >1: vkenv is faster).

Scenes: ``sun``, assets/scenes/sun-spheres.toml, two rough spheres (roughness 0.2 and
0.3, one gold) under sky-hdr's small sun; ``default``, the default scene (a mirror sphere
and a rough gold knot under the studio); ``room``, assets/scenes/room.toml (a mirror
sphere and cube and a rough knot in a box-projected room, the walls the path tracer's
geometry); ``gltf``, assets/scenes/gltf.toml (the shipped glTF model: normal-mapped tiles,
gold, copper and red plastic under the studio), its materials single scattering and the
path tracer's BSDF their own (`vkenv.truth_pbr.own_bsdf`: one model on both sides). Each
traced with two bounces (`--bounces`), 160x120, 4x MSAA (the default: the silhouettes'
coverage).
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv import Renderer, default_scene, load_scene  # noqa: E402
from vkenv.denoise import denoised  # noqa: E402
from vkenv.scene import Scene  # noqa: E402
from vkenv.truth import single_scattering  # noqa: E402

VKENV_SETTINGS = ((4, 1), (16, 1), (64, 1), (64, 4), (64, 16))
MITSUBA_SPP = (4, 16, 64, 256, 1024)
ERRORS = (0.20, 0.10, 0.05, 0.03, 0.02)
# a setting whose timed frames have taken this long is not timed again (its median is of
# fewer frames)
LONG_S = 20.0
# vkenv's ways, by name: how a rough lobe draws (render.light_sampling) and where paths
# start (render.trace_stage: the compute pass over the surfaces, or the fragment stage)
MODES = {
    "lobe": {"light_sampling": "lobe", "trace_stage": "compute"},
    "mis": {"light_sampling": "mis", "trace_stage": "compute"},
    "mis-fragment": {"light_sampling": "mis", "trace_stage": "fragment"},
    "mis-oidn": {"light_sampling": "mis", "trace_stage": "compute", "denoise": True},
}


def scenes(bounces: int = 2) -> dict[str, Scene]:
    def small(s: Scene, bounces: int) -> Scene:
        r = replace(s.render, width=160, height=120, samples=4, reflections="traced",
                    bounces=bounces)  # fmt: skip
        return replace(s, render=r)

    d = default_scene()
    d = replace(d, environment=replace(d.environment, background=False))
    sun = load_scene(ROOT / "assets" / "scenes" / "sun-spheres.toml")
    room = load_scene(ROOT / "assets" / "scenes" / "room.toml")
    # single scattering, as its truth's own BSDF (TRUTH_BRDF) scatters
    gltf = single_scattering(load_scene(ROOT / "assets" / "scenes" / "gltf.toml"))
    named = (("sun", sun), ("default", d), ("room", room), ("gltf", gltf))
    return {name: small(s, bounces) for name, s in named}


# the path tracer's BSDF for a scene's glTF materials (`vkenv.truth.mitsuba_scene`'s brdf):
# the metal-rough BRDF itself, so that both sides render one model and the error is the
# sampling's (Mitsuba's principled differs in its diffuse: docs/scene-gltf.md)
TRUTH_BRDF = {"gltf": "own"}


def mitsuba(variant: str):
    """Mitsuba in ``variant`` (`vkenv.truth.mitsuba_variant`: an llvm variant finds an LLVM
    >= 16, or refuses in one line), with vkenv's plugins registered."""
    from vkenv.truth import _mitsuba, mitsuba_variant

    mitsuba_variant(variant, "bench_vs_truth")
    return _mitsuba()


def errors(img: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> tuple[float, int]:
    """Relative mean absolute error over ``mask`` (`vkenv accuracy --scene`'s), and the
    pixels over 5x the reference."""
    from vkenv.accuracy.scene import relative_error

    e = relative_error(img, ref, mask)
    lum, ref_lum = img.mean(-1), ref.mean(-1)
    return e, int(((lum > 5 * ref_lum + 1e-3) & mask).sum())


def at_equal_error(curve: list[tuple[float, float]], target: float) -> float | None:
    """The time (log-log interpolated) a curve of (seconds, error) reaches ``target``."""
    pts = sorted(curve)
    for (t0, e0), (t1, e1) in itertools.pairwise(pts):
        if (e0 - target) * (e1 - target) <= 0 and e0 != e1:
            f = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
    return None


def run_scene(
    name: str, scene: Scene, repeat: int, truth_spp: int, variant: str, modes: list[str]
) -> None:
    from vkenv.truth import mitsuba_scene

    mi = mitsuba(variant)
    with tempfile.TemporaryDirectory(prefix="vkenv-bench-") as tmp:
        brdf = TRUTH_BRDF.get(name, "principled")
        desc = mitsuba_scene(scene, Path(tmp), samples=4, max_depth=16, brdf=brdf)
        world = mi.load_dict(desc)
        t0 = time.perf_counter()
        ref = np.array(mi.render(world, spp=truth_spp, seed=12345), np.float32)[..., :3]
        took = time.perf_counter() - t0
        with Renderer(scene, float_output=True) as r:
            shown = r.aovs(("object",))["object"] >= 0
            device = r.info.device
        print(f"{name}: reference {variant} {truth_spp} spp in {took:.1f} s; vkenv on {device}")
        rows: dict[str, list[tuple[float, float]]] = {m: [] for m in (*modes, "mitsuba")}
        jobs = [(how, p, a) for p, a in VKENV_SETTINGS for how in modes]
        jobs += [("mitsuba", spp, 1) for spp in MITSUBA_SPP]
        for how, paths, passes in jobs:
            times = []
            if how == "mitsuba":
                np.array(mi.render(world, spp=paths, seed=99))  # compiles, untimed
                for k in range(repeat):
                    t = time.perf_counter()
                    img = np.array(mi.render(world, spp=paths, seed=k), np.float32)[..., :3]
                    times.append(time.perf_counter() - t)
                label = f"Mitsuba {variant} {paths} spp"
            else:
                settings = {**MODES[how], "trace_samples": paths, "accumulate": passes}
                denoise = settings.pop("denoise", False)
                s = replace(scene, render=replace(scene.render, **settings))
                with Renderer(s, float_output=True) as r:
                    frame = (lambda r=r: denoised(r)) if denoise else r.render
                    frame()  # compiles
                    while len(times) < repeat and sum(times) < LONG_S:
                        t = time.perf_counter()
                        img = np.asarray(frame())[..., :3]
                        times.append(time.perf_counter() - t)
                label = f"vkenv {how:12s} {paths:3d} x {passes:2d}"
            sec = statistics.median(times)
            e, hot = errors(img, ref, shown)
            rows[how].append((sec, e))
            print(f"  {label:32s} {sec * 1e3:9.1f} ms  error {100 * e:6.2f}%  over 5x: {hot}",
                  flush=True)  # fmt: skip
        for how in modes:
            parts = []
            for target in ERRORS:
                a, b = at_equal_error(rows[how], target), at_equal_error(rows["mitsuba"], target)
                parts.append(f"{100 * target:.0f}%: " + (f"{b / a:.2f}x" if a and b else "-"))
            print(f"  speed-up of vkenv {how} over Mitsuba at equal error: " + ", ".join(parts))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="sun,default,room,gltf")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--bounces",
        type=int,
        default=2,
        help="vkenv's traced bounces (2 by default; the path tracer's depth is 16 either way)",
    )
    ap.add_argument("--truth-spp", type=int, default=4096)
    ap.add_argument(
        "--variant",
        default="llvm_ad_rgb",
        help="Mitsuba's variant (llvm_ad_rgb, its fastest on a CPU, needs LLVM >= 16, found "
        "here where Debian's libllvm19 is; scalar_rgb: the project's truth)",
    )
    ap.add_argument(
        "--modes",
        default="lobe,mis,mis-oidn",
        help=f"vkenv's ways, comma-separated, of {', '.join(MODES)}",
    )
    args = ap.parse_args()
    modes = args.modes.split(",")
    if not set(modes) <= set(MODES):
        ap.error(f"--modes: each one of {', '.join(MODES)}")
    print(f"{time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, "
          f"vkenv {args.bounces} bounces")  # fmt: skip
    table = scenes(args.bounces)
    unknown = set(args.scenes.split(",")) - set(table)
    if unknown:
        ap.error(f"--scenes: each one of {', '.join(table)}")
    for name in args.scenes.split(","):
        run_scene(name, table[name], args.repeat, args.truth_spp, args.variant, modes)
    print(f"load {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
