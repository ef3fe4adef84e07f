#!/usr/bin/env python3
"""Rays a CPU second: vkenv's traced reflections against Embree, the ceiling (docs/traced.md).

The scene is bench_traced.py's mirror torus that sees itself (16 k, 100 k and 1 M
triangles), traced with one bounce at one sample a pixel, so each covered pixel casts one
reflected ray. vkenv's rays a second are its traced frame less its environment-only
frame, over the pixels the torus covers, in wall time and in CPU time (the process's, all
threads: lavapipe's rasterizer threads run the rays). The same rays go through Mitsuba 3's
ray intersection (its `llvm_ad_rgb` variant, Embree underneath) as one batch: the torus's
world-space triangles as vkenv traces them, each pixel centre's camera ray met on them,
reflected about the triangle's own normal (vkenv reflects about the interpolated one: the
same distribution of rays, not bit for bit the same ones), timed after a warm-up call, on
all threads and on one.

    .venv/bin/python benchmarks/bench_rays.py [--frames 5] [--segments 128 320 1024]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_traced import torus

from vkenv import Renderer
from vkenv.prepare import prepare
from vkenv.uniforms import frame_matrices


def frame_times(r: Renderer, n: int) -> tuple[float, float]:
    """Median wall and CPU seconds of ``n`` frames (after one untimed)."""
    r.render()
    wall, cpu = [], []
    for _ in range(n):
        w0, c0 = time.perf_counter(), time.process_time()
        r.render()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


def vkenv_rates(segments: int, frames: int, kinds: tuple[str, ...]) -> dict[str, tuple]:
    """{traversal: (rays, rays a wall second, rays a CPU second)}."""
    plain = torus(segments, samples=1)
    with Renderer(plain, float_output=True) as r:
        shown = int((r.aovs(("object",))["object"] >= 0).sum())
    with Renderer(plain) as r:
        env_wall, env_cpu = frame_times(r, frames)
    out = {}
    for kind in kinds:
        traced = torus(segments, samples=1, reflections="traced", bounces=1, traversal=kind)
        with Renderer(traced) as r:
            wall, cpu = frame_times(r, frames)
        out[kind] = (shown, shown / max(wall - env_wall, 1e-6), shown / max(cpu - env_cpu, 1e-6))
    return out


def camera_rays(scene) -> tuple[np.ndarray, np.ndarray]:
    """Each pixel centre's ray from the eye (world space): origins, unit directions."""
    r = scene.render
    m = frame_matrices(scene)
    x = (np.arange(r.width) + 0.5) / r.width * 2 - 1
    y = (np.arange(r.height) + 0.5) / r.height * 2 - 1
    gx, gy = np.meshgrid(x, y)
    ndc = np.stack([gx, gy, np.full_like(gx, 0.5), np.ones_like(gx)], -1).reshape(-1, 4)
    eye = ndc @ m.inv_proj.T
    eye = eye[:, :3] / eye[:, 3:]
    d = eye @ m.inv_view[:3, :3].T
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.broadcast_to(np.asarray(scene.camera.eye, float), d.shape)
    return o, d


def embree_rates(segments: int, repeat: int) -> tuple[int, float, float, float]:
    """(rays, rays a wall second on all threads, a CPU second there, a second on one
    thread) of Mitsuba's closest-hit queries on the torus's reflected rays."""
    import drjit as dr
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    scene = torus(segments, samples=1, reflections="traced", bounces=1)
    tri = prepare(scene).trace.triangles[:, :3, :3].astype(np.float32)
    mesh = mi.Mesh("torus", len(tri) * 3, len(tri))
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(tri.reshape(-1))
    params["faces"] = mi.UInt32(np.arange(len(tri) * 3, dtype=np.uint32))
    params.update()
    world = mi.load_dict({"type": "scene", "torus": mesh})

    def rays(o: np.ndarray, d: np.ndarray):
        return mi.Ray3f(mi.Point3f(*(mi.Float(o[:, k]) for k in range(3))),
                        mi.Vector3f(*(mi.Float(d[:, k]) for k in range(3))))  # fmt: skip

    o, d = camera_rays(scene)
    si = world.ray_intersect(rays(o, d))
    hit = np.array(si.is_valid())
    p = np.stack([np.array(c) for c in si.p], 1)[hit]
    n = np.stack([np.array(c) for c in si.n], 1)[hit]
    v = d[hit]
    n = np.where((np.sum(n * v, 1) > 0)[:, None], -n, n)  # the side the eye sees
    r = v - 2 * np.sum(v * n, 1, keepdims=True) * n
    origin = p + 3e-5 * np.maximum(np.abs(p).max(1, keepdims=True), 1.0) * n
    batch = rays(origin, r)

    def timed() -> tuple[float, float]:
        # compiled (and cached) before the clock; kernels run asynchronously: waited for
        dr.eval(world.ray_intersect_preliminary(batch).t)
        dr.sync_thread()
        walls, cpus = [], []
        for _ in range(repeat):
            w0, c0 = time.perf_counter(), time.process_time()
            dr.eval(world.ray_intersect_preliminary(batch).t)
            dr.sync_thread()
            walls.append(time.perf_counter() - w0)
            cpus.append(time.process_time() - c0)
        return statistics.median(walls), statistics.median(cpus)

    wall, cpu = timed()
    threads = dr.thread_count()
    dr.set_thread_count(1)
    one, _ = timed()
    dr.set_thread_count(threads)
    count = len(origin)
    return count, count / wall, count / cpu, count / one


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=5, help="frames (and batches) a median")
    ap.add_argument("--segments", type=int, nargs="+", default=[128, 320, 1024])
    ap.add_argument("--traversal", nargs="+", default=["bvh", "ray-query"])
    args = ap.parse_args()
    print(
        f"{time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; "
        "mirror torus 320x240, 1 bounce, 1 sample a pixel; M rays a second"
    )
    print("| triangles | rays | renderer | a wall second | a CPU second | one thread |")
    print("|---|---|---|---|---|---|")
    for segments in args.segments:
        tris = prepare(torus(segments, reflections="traced", bounces=1)).trace.triangle_count
        rates = vkenv_rates(segments, args.frames, tuple(args.traversal))
        for kind, (shown, wall, cpu) in rates.items():
            print(f"| {tris} | {shown} | vkenv, {kind} | {wall / 1e6:.2f} | {cpu / 1e6:.2f} | |")
        count, wall, cpu, one = embree_rates(segments, args.frames)
        print(
            f"| {tris} | {count} | Mitsuba 3 (Embree) | {wall / 1e6:.2f} | {cpu / 1e6:.2f} | "
            f"{one / 1e6:.2f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
