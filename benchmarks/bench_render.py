#!/usr/bin/env python3
"""Render timings: prints medians of several runs (never asserts on time).

    .venv/bin/python benchmarks/bench_render.py [--repeat N] [--device D]

Figures: cold start of `vkenv render` to a PNG; per-frame time of the default scene at 512²
and 1024²; the lecture's reference scene (one mirror sphere, 128x64 segments, 256² cube,
seamless, mipmapped, no skybox) at 512² and 1024², to compare with the lecture's OpenGL
shaders through moderngl on the same llvmpipe (about 24 ms and 57-69 ms on a 2-core
machine); mip-chain generation for a 1024² cube; per-frame time inside a turntable; and
where a frame's time goes (uniforms, GPU, readback). Every row pairs two renderers and
interleaves their frames: a scene with the OpenGL backend (the lecture's GLSL 400 shaders,
moderngl on EGL; meshes even where Vulkan ray-casts the spheres, render.spheres =
analytic), the lecture's sphere before its skybox with the analytic floor (one full-screen
pass ray-casting the sphere, one lookup a pixel: shaders/glsl/floor_sphere.frag), the
skybox alone, the floor of one lookup a pixel, and the planned renderer with one that
builds everything (`--everything`, docs/plan.md).
"""

from __future__ import annotations

import argparse
import os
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


def cold_start(repeat: int, device=None) -> list[float]:
    out = []
    chosen = ["--device", str(device)] if device is not None else []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "vkenv.cli", "render", "-q", "-o", str(Path(tmp) / "a.png"),
                 *chosen],
                check=True,
                cwd=ROOT,
            )  # fmt: skip
            out.append((time.perf_counter() - t0) * 1e3)
    return out


def _sized(scene, size: int):
    return replace(scene, render=replace(scene.render, width=size, height=size))


def vulkan(scene, device=None, everything=False):
    """A Vulkan renderer of ``scene`` at a size: as planned, or with everything on."""
    return lambda size: Renderer(_sized(scene, size), device=device, everything=everything)


def opengl(scene):
    def make(size: int):
        from vkenv.gl import GLRenderer

        return GLRenderer(_sized(scene, size))

    return make


def analytic_floor(scene, device=None):
    """The floor of a mirror sphere and its skybox: ``scene``'s skybox alone, its fragment
    stage swapped for shaders/glsl/floor_sphere.frag (one full-screen pass, one lookup a
    pixel, the unit sphere at the origin ray-cast in it), a pass of its own put in the
    skybox's place: a yardstick, not a way to render."""

    from vkenv.passes import PASSES
    from vkenv.passes.scene import SkyboxPass
    from vkenv.prepare import prepare

    class FloorPass(SkyboxPass):
        """The skybox's pass with floor_sphere.frag for its fragment stage."""

        def draw_list(self, frame):
            from vkenv.gpu.frame import FullScreenDraw
            from vkenv.variants import Variant

            constants = frame.prepared.skybox_constants
            floor = Variant("floor_sphere")
            pipeline = frame.pipeline(Variant("skybox"), constants, False, fragment=floor)
            return [FullScreenDraw(pipeline)]

    passes = tuple(FloorPass() if p.name == "skybox" else p for p in PASSES)

    def make(size: int):
        sized = _sized(scene, size)
        return Renderer(sized, device=device, prepared=prepare(sized, passes=passes))

    return make


def paired_times(make_a, make_b, size: int, frames: int):
    """A's and B's frames interleaved (A, B, A, B ...) after two untimed frames each:
    their totals (ms), A's median parts, and each pair's A/B ratio; B's totals None (and
    the reason in place of the ratios) where B cannot be made."""
    a = make_a(size)
    try:
        b = make_b(size)
    except VkenvError as exc:
        b, why = None, exc
    try:
        for r in (a, b) if b is not None else (a,):
            r.render()  # the first draw compiles the shaders (LLVM on lavapipe)
            r.render()
        totals, b_totals, ratios = [], [], []
        parts = {"uniforms": [], "gpu": [], "readback": []}
        for _ in range(frames):
            a.render()
            totals.append(a.times.total_ms)
            parts["uniforms"].append(a.times.uniforms_ms)
            parts["gpu"].append(a.times.gpu_ms)
            parts["readback"].append(a.times.readback_ms)
            if b is not None:
                b.render()
                b_totals.append(b.times.total_ms)
                ratios.append(totals[-1] / b_totals[-1])
        split = {k: statistics.median(v) for k, v in parts.items()}
        if b is None:
            return totals, split, None, str(why)
        return totals, split, b_totals, ratios
    finally:
        a.close()
        if b is not None:
            b.close()


def mip_chain_ms(size: int, repeat: int, device) -> list[float]:
    from vkenv.envdata import host_environment
    from vkenv.environment import generate_faces
    from vkenv.gpu import Context, sync
    from vkenv.gpu.cube import CubeMap, record_mip_chain

    faces = generate_faces("sky", 64).faces.repeat(size // 64, axis=1).repeat(size // 64, axis=2)
    with Context(device) as ctx:
        cube = CubeMap(ctx, host_environment(type(generate_faces("sky", 1))(faces, "bench")))

        def record(cb):
            sync.use(cb, cube.image, "transfer-dst", 0, 1)  # level 0 as if just written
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
    n, device = args.repeat, args.device
    print(f"cold start, vkenv render to PNG    {median_ms(cold_start(max(3, n // 3), device))}")
    print(
        f"{time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; "
        f"two renderers' frames interleaved, {n} pairs a row"
    )
    rows = []

    def with_(scene, render=None, environment=None, objects=None):
        return replace(
            scene,
            render=replace(scene.render, **(render or {})),
            environment=replace(scene.environment, **(environment or {})),
            objects=scene.objects if objects is None else objects,
        )

    def vulkan_on(scene, everything=False):  # on the device asked for
        return vulkan(scene, device, everything)

    analytic = {"spheres": "analytic"}
    lecture = scene_from_dict(LECTURE_SCENE)
    lecture_unorm = with_(lecture, {"color": "lecture"})
    default = default_scene()
    default_1x = with_(default, {"samples": 1})
    default_unorm = with_(default, {"color": "lecture"})
    # the lecture's sphere in front of its skybox, against the floor of that picture
    lecture_sky = with_(lecture, environment={"background": True})
    # the floor of a lookup a pixel: the skybox alone, full screen (no object, no depth)
    sky_alone = with_(lecture_sky, objects=())
    for label, a, b, versus in (
        ("default scene, MSAA 4x", vulkan_on(default), opengl(default), "OpenGL"),
        ("default scene, 1x", vulkan_on(default_1x), opengl(default_1x), "OpenGL"),
        # the lecture's UNORM formats: lavapipe's sRGB decode, encode and resolve left out
        ("default, UNORM, 4x", vulkan_on(default_unorm), opengl(default_unorm), "OpenGL"),
        (
            "default, analytic, 4x",
            vulkan_on(with_(default, analytic)),
            opengl(default),
            "OpenGL (mesh)",
        ),
        (
            "default, analytic, 1x",
            vulkan_on(with_(default_1x, analytic)),
            opengl(default_1x),
            "OpenGL (mesh)",
        ),
        ("lecture sphere, sRGB", vulkan_on(lecture), opengl(lecture), "OpenGL"),
        ("lecture sphere, UNORM", vulkan_on(lecture_unorm), opengl(lecture_unorm), "OpenGL"),
        (
            "lecture, analytic",
            vulkan_on(with_(lecture, analytic)),
            opengl(lecture),
            "OpenGL (mesh)",
        ),
        (
            "lecture + sky, mesh",
            vulkan_on(lecture_sky),
            analytic_floor(sky_alone, device),
            "analytic floor",
        ),
        (
            "lecture + sky, analytic",
            vulkan_on(with_(lecture_sky, analytic)),
            analytic_floor(sky_alone, device),
            "analytic floor",
        ),
        (
            "floor: analytic sphere",
            analytic_floor(sky_alone, device),
            opengl(lecture_sky),
            "OpenGL (mesh)",
        ),
        ("floor: skybox alone", vulkan_on(sky_alone), opengl(sky_alone), "OpenGL"),
        # what the plan saves (docs/plan.md): the same scenes with every resource built
        (
            "default scene, planned",
            vulkan_on(default),
            vulkan_on(default, everything=True),
            "everything on",
        ),
        (
            "lecture sphere, planned",
            vulkan_on(lecture),
            vulkan_on(lecture, everything=True),
            "everything on",
        ),
    ):
        for size in (512, 1024):
            totals, parts, b_totals, ratios = paired_times(a, b, size, n)
            split = ", ".join(f"{k} {v:.2f}" for k, v in parts.items())
            print(f"Vulkan {label:24s} {size:4d}²  {median_ms(totals)}  [{split}]")
            if b_totals is None:
                print(f"  {versus:22s} {size:4d}²  unavailable: {ratios}")
                continue
            print(
                f"  {versus:22s} {size:4d}²  {median_ms(b_totals)}  [ratio "
                f"median {statistics.median(ratios):.2f}, min {min(ratios):.2f} of the pairs]"
            )
            rows.append((f"{label} {size}²", totals, versus, b_totals, ratios))
    print(
        "\n| scene | Vulkan (median, min) | against | its time (median, min) "
        + "| ratio (median, min) |"
    )
    print("|---|---|---|---|---|")
    for name, a, versus, b, r in rows:
        print(
            f"| {name} | {statistics.median(a):.1f}, {min(a):.1f} ms | {versus} | "
            f"{statistics.median(b):.1f}, {min(b):.1f} ms | "
            f"{statistics.median(r):.2f}, {min(r):.2f} |"
        )
    print(f"mip chain, 1024² cube, 6 faces     {median_ms(mip_chain_ms(1024, n, args.device))}")
    print(f"turntable frame, default 512²      {median_ms(turntable_ms(n, args.device))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
