"""Traced paths from the surfaces the raster saw (render.trace_stage = compute: a compute
pass over the G-buffer, vkenv/passes/trace_surfaces.py) against the fragment stage tracing
every pixel itself (trace_stage = fragment): the same paths, numbered alike, from the same
points, so the two pictures agree but for rounding (the compute pass finds the point from
the view depth) wherever rays are traced, edges of multisampled pixels included (where a
pixel's centre shows another object, or none, the fragment stage traces it)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from helpers import save_failure
from test_traced import small_default, traced

from vkenv.prepare import prepare
from vkenv.renderer import Renderer
from vkenv.scene import Scene


def scene(samples: int, mirrors: bool, **render) -> Scene:
    """The default scene at 96x72, coarsely tessellated, traced with two bounces and four
    paths, its objects mirrors where ``mirrors``."""
    sc = small_default(96, 72, mirrors)
    settings = {"samples": samples, "bounces": 2, "trace_samples": 4, **render}
    return traced(sc, **settings)


def both(ctx, sc: Scene) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """The picture traced from the surfaces, the fragment stage's, and the passes the first
    recorded."""
    out = []
    for stage in ("compute", "fragment"):
        s = replace(sc, render=replace(sc.render, trace_stage=stage))
        with Renderer(s, context=ctx, float_output=True) as r:
            out.append(np.asarray(r.render())[..., :3].astype(np.float64))
            if stage == "compute":
                passes = list(r.info.passes)
    return out[0], out[1], passes


def relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Each pixel's largest channel difference relative to its brightness."""
    return np.abs(a - b).max(-1) / np.maximum(np.maximum(a, b).max(-1), 1e-3)


def test_mirrors_traced_from_the_surfaces_are_the_fragment_stages(ctx):
    """Mirrors, one path a pixel from its centre: the same rays. Measured on lavapipe 25:
    no pixel 1% apart, the means within 1e-6 (drawing every traced pixel black from the
    compute pass, or its light at another pixel, moves most)."""
    compute, fragment, passes = both(ctx, scene(1, mirrors=True))
    assert any("trace_surfaces" in line for line in passes), passes
    rel = relative(compute, fragment)
    far = float((rel > 0.01).mean())
    if far > 0.001:
        save_failure("trace-surfaces-mirrors", compute=compute, fragment=fragment)
    assert far <= 0.001, f"{far:.2%} of pixels over 1% apart"
    assert abs(compute.mean() / fragment.mean() - 1) <= 1e-4


def test_multisampled_pixels_trace_their_paths_once(ctx):
    """4x multisampled, the compute pass traces a pixel's paths once, from its centre: the
    picture is the one-sample picture but at the silhouettes, which the raster's coverage
    blends (the fragment stage traces an edge whose centre shows another object, or
    none). The fragment stage alone traces once a triangle covering the pixel, so 14-18%
    of its pixels (those an inner edge of the mesh crosses) average two or three traces.
    Measured: 2.9-3.1% of pixels over 5% from the one-sample picture, the means within
    0.03-0.05% (reading the compute pass's light at an edge whose centre shows the sky, where
    it is black, darkens the silhouettes)."""
    for mirrors in (True, False):
        sc = scene(4, mirrors=mirrors)
        compute, _, _ = both(ctx, sc)
        one = replace(sc, render=replace(sc.render, samples=1, trace_stage="fragment"))
        with Renderer(one, context=ctx, float_output=True) as r:
            single = np.asarray(r.render())[..., :3].astype(np.float64)
        far = float((relative(compute, single) > 0.05).mean())
        mean = compute.mean() / single.mean() - 1
        if far > 0.05 or abs(mean) > 0.003:
            save_failure("trace-surfaces-msaa", compute=compute, single=single)
        assert far <= 0.05, f"{far:.2%} of pixels over 5% apart"
        assert abs(mean) <= 0.003, f"the means {mean:+.3%} apart"


def test_rough_paths_traced_from_the_surfaces_are_the_fragment_stages(ctx):
    """The gold knot rough: each pixel's paths the same draws from the same points of the
    pixel (`vkenv.samples`), so the noise is the same noise. Measured: 0.04% of pixels
    over 1% apart, none over 5%, the means within 1.4e-6; one path a pixel from its centre
    (the object's flag of many paths lost), or points from the pixel's other corner, moves
    most pixels."""
    sc = scene(1, mirrors=False, accumulate=2)
    compute, fragment, _ = both(ctx, sc)
    rel = relative(compute, fragment)
    far = float((rel > 0.05).mean())
    mean = compute.mean() / fragment.mean() - 1
    if far > 0.002 or abs(mean) > 0.001:
        save_failure("trace-surfaces-rough", compute=compute, fragment=fragment)
    assert far <= 0.002, f"{far:.2%} of pixels over 5% apart"
    assert abs(mean) <= 0.001, f"the means {mean:+.3%} apart"


def test_the_plan_counts_the_traced_light_and_culls_it_for_the_fragment_stage():
    sc = scene(4, mirrors=True)
    w, h = sc.render.width, sc.render.height
    items = {i.name: i for i in prepare(sc).plan.items}
    light = next(i for n, i in items.items() if n.startswith("traced light"))
    assert light.present and light.bytes == w * h * 16
    surfaces = next(i for n, i in items.items() if n.startswith("surfaces (G-buffer)"))
    assert surfaces.present
    frag = prepare(replace(sc, render=replace(sc.render, trace_stage="fragment")))
    items = {i.name: i for i in frag.plan.items}
    assert not next(i for n, i in items.items() if n.startswith("traced light")).present
    assert not next(i for n, i in items.items() if n.startswith("surfaces (G-buffer)")).present
