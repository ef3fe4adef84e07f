#!/usr/bin/env python3
"""Render timings: prints medians of several runs (never asserts on time).

    .venv/bin/python benchmarks/bench_render.py [--repeat N] [--device D]

Figures: cold start of `vkenv render` to a PNG; per-frame time of the default scene at 512²
and 1024²; the lecture's reference scene (one mirror sphere, 128x64 segments, 256² cube,
seamless, mipmapped, no skybox) at 512² and 1024², to compare with the lecture's OpenGL
shaders through moderngl on the same llvmpipe (about 24 ms and 57-69 ms on a 2-core
machine); mip-chain generation for a 1024² cube; per-frame time inside a turntable; and
where a frame's time goes (uniforms, GPU, readback). Every scene is also drawn through the
OpenGL backend (the lecture's GLSL 400 shaders, moderngl on EGL) in the same run, so the
Vulkan/OpenGL ratios compare like with like.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vkenv import Renderer, VkenvError, default_scene, scene_from_dict  # noqa: E402

LECTURE_SCENE = {
    "camera": {"eye": [0, 0, 3], "target": [0, 0, 0], "fov_y": 45},
    "environment": {"source": "sky", "size": 256, "seamless": True, "background": False},
    "render": {"samples": 1},
    "objects": [{"shape": "sphere", "segments": 128, "material": {"model": "mirror"}}],
}


def median_ms(samples: list[float]) -> str:
    return f"{statistics.median(samples):7.2f} ms (min {min(samples):.2f}, n={len(samples)})"


def cold_start(repeat: int) -> list[float]:
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "vkenv.cli", "render", "-q", "-o", str(Path(tmp) / "a.png")],
                check=True,
                cwd=ROOT,
            )
            out.append((time.perf_counter() - t0) * 1e3)
    return out


def _make(scene, size: int, device, gl: bool):
    scene = replace(scene, render=replace(scene.render, width=size, height=size))
    if gl:
        from vkenv.gl import GLRenderer

        return GLRenderer(scene)
    return Renderer(scene, device=device)


def paired_times(scene, size: int, frames: int, device):
    """Vulkan and OpenGL frames of ``scene`` interleaved (A, B, A, B ...) after two untimed
    frames each: their totals (ms), the Vulkan frame's median parts, and each pair's
    Vulkan/OpenGL ratio; OpenGL's None where it is unavailable."""
    vk_r = _make(scene, size, device, gl=False)
    try:
        gl_r = _make(scene, size, None, gl=True)
    except VkenvError as exc:
        gl_r, why = None, exc
    try:
        for r in (vk_r, gl_r) if gl_r is not None else (vk_r,):
            r.render()  # the first draw compiles the shaders (LLVM on lavapipe)
            r.render()
        totals, gl_totals, ratios = [], [], []
        parts = {"uniforms": [], "gpu": [], "readback": []}
        for _ in range(frames):
            vk_r.render()
            totals.append(vk_r.times.total_ms)
            parts["uniforms"].append(vk_r.times.uniforms_ms)
            parts["gpu"].append(vk_r.times.gpu_ms)
            parts["readback"].append(vk_r.times.readback_ms)
            if gl_r is not None:
                gl_r.render()
                gl_totals.append(gl_r.times.total_ms)
                ratios.append(totals[-1] / gl_totals[-1])
        split = {k: statistics.median(v) for k, v in parts.items()}
        if gl_r is None:
            return totals, split, None, str(why)
        return totals, split, gl_totals, ratios
    finally:
        vk_r.close()
        if gl_r is not None:
            gl_r.close()


def mip_chain_ms(size: int, repeat: int, device) -> list[float]:
    from vkenv.envdata import host_environment
    from vkenv.environment import generate_faces
    from vkenv.gpu import Context
    from vkenv.gpu.commands import SHADER_READ, TRANSFER_DST, transition
    from vkenv.gpu.cube import CubeMap, record_mip_chain

    faces = generate_faces("sky", 64).faces.repeat(size // 64, axis=1).repeat(size // 64, axis=2)
    with Context(device) as ctx:
        cube = CubeMap(ctx, host_environment(type(generate_faces("sky", 1))(faces, "bench")))

        def record(cb):
            transition(cb, cube.image, SHADER_READ, TRANSFER_DST, 0, 1)
            record_mip_chain(cb, cube.image)

        out = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            ctx.submit("bench mips", record)
            out.append((time.perf_counter() - t0) * 1e3)
        cube.destroy()
    return out


def turntable_ms(frames: int, device) -> list[float]:
    scene = default_scene()
    scene = replace(scene, render=replace(scene.render, width=512, height=512))
    with Renderer(scene, device=device) as r:
        r.render()
        out = []
        t0 = time.perf_counter()
        for _ in r.turntable(frames):
            t1 = time.perf_counter()
            out.append((t1 - t0) * 1e3)
            t0 = t1
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15, help="runs per figure")
    ap.add_argument("--device", help="Vulkan device index or name")
    args = ap.parse_args()
    n = args.repeat
    lecture = scene_from_dict(LECTURE_SCENE)
    print(f"cold start, vkenv render to PNG    {median_ms(cold_start(max(3, n // 3)))}")
    lecture_unorm = scene_from_dict({**LECTURE_SCENE, "render": {"samples": 1, "color": "lecture"}})
    default_1x = replace(default_scene(), render=replace(default_scene().render, samples=1))
    import os

    print(
        f"{time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; "
        f"Vulkan and OpenGL frames interleaved, {n} pairs a row"
    )
    rows = []
    # the floor of a lookup a pixel: the skybox alone, full screen (no object, no depth)
    floor = scene_from_dict(
        {**LECTURE_SCENE, "environment": {**LECTURE_SCENE["environment"], "background": True},
         "objects": []}
    )  # fmt: skip
    for label, scene in (
        ("default scene, MSAA 4x", default_scene()),
        ("default scene, 1x", default_1x),
        ("lecture sphere, sRGB", lecture),
        ("lecture sphere, UNORM", lecture_unorm),
        ("floor: skybox alone", floor),
    ):
        for size in (512, 1024):
            totals, parts, gl_totals, ratios = paired_times(scene, size, n, args.device)
            split = ", ".join(f"{k} {v:.2f}" for k, v in parts.items())
            print(f"Vulkan {label:22s} {size:4d}²  {median_ms(totals)}  [{split}]")
            if gl_totals is None:
                print(f"OpenGL {label:22s} {size:4d}²  unavailable: {ratios}")
                continue
            print(
                f"OpenGL {label:22s} {size:4d}²  {median_ms(gl_totals)}  [Vulkan/OpenGL "
                f"median {statistics.median(ratios):.2f}, min {min(ratios):.2f} of the pairs]"
            )
            rows.append((f"{label} {size}²", totals, gl_totals, ratios))
    print("\n| scene | Vulkan (median, min) | OpenGL (median, min) | Vulkan/OpenGL (median, min) |")
    print("|---|---|---|---|")
    for name, a, b, r in rows:
        print(
            f"| {name} | {statistics.median(a):.1f}, {min(a):.1f} ms | "
            f"{statistics.median(b):.1f}, {min(b):.1f} ms | "
            f"{statistics.median(r):.2f}, {min(r):.2f} |"
        )
    print(f"mip chain, 1024² cube, 6 faces     {median_ms(mip_chain_ms(1024, n, args.device))}")
    print(f"turntable frame, default 512²      {median_ms(turntable_ms(n, args.device))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
