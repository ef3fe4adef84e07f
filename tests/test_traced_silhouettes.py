"""Where a traced pixel's paths start at a silhouette (shaders/glsl/trace_pixel.glsl): each
path from its own point of the pixel, where the eye's ray through that point meets the
object; a point past the silhouette from the raster's point. Known answers in a white
furnace, on a torus knot: a curved, self-occluding mesh whose facets are about a pixel."""

from __future__ import annotations

import numpy as np
import pytest

from vkenv.materials import Material
from vkenv.prepare import prepare
from vkenv.renderer import Renderer
from vkenv.scene import Camera, Environment, RenderSettings, Scene, SceneObject


def knot(white: str, stage: str, paths: int, passes: int, multiscatter: bool) -> Scene:
    m = Material(model="pbr", base_colour=(1, 1, 1), metallic=1.0, roughness=0.3,
                 multiscatter=multiscatter)  # fmt: skip
    return Scene(
        camera=Camera(eye=(0, 0.5, 3.2), target=(0, 0, 0), fov_y=40.0),
        environment=Environment(source=white),
        objects=(SceneObject(shape="knot", material=m),),
        render=RenderSettings(width=64, height=48, samples=1, reflections="traced",
                              bounces=2, trace_samples=paths, accumulate=passes,
                              trace_stage=stage),
    )  # fmt: skip


def render_in_chunks(ctx, scene: Scene, monkeypatch, chunks: int) -> tuple[np.ndarray, np.ndarray]:
    """The picture (grey: the channels' mean) with each pass's paths drawn in ``chunks``
    submissions, and its silhouette: the pixels whose 4-neighbours' objects differ."""
    from vkenv import budget

    r = scene.render
    if chunks > 1:  # room for paths / chunks a pixel, each bounce with its shadow ray
        work = r.width * r.height * budget.RAY_WORK * (r.trace_samples // chunks) * r.bounces * 2
        monkeypatch.setattr(budget, "SUBMIT_WORK", work)
    prepared = prepare(scene, float_output=True)
    # traced (the raster's split-sum is white in a white furnace too), in the chunks asked
    assert 0 in prepared.traced.traced, prepared.traced.why
    assert prepared.trace_chunks == chunks, prepared.trace_chunks
    with Renderer(scene, context=ctx, float_output=True, prepared=prepared) as rr:
        img = rr.render()[..., :3].mean(-1)
        obj = rr.aovs(("object",))["object"] >= 0
    rim = np.zeros_like(obj)
    for axis in (0, 1):
        for step in (1, -1):
            rim |= np.roll(obj, step, axis) != obj
    return img, rim


@pytest.mark.parametrize("stage", ["compute", "fragment"])
def test_a_white_knots_silhouette_is_white_in_a_white_furnace(ctx, white, monkeypatch, stage):
    """A white metal knot (multiple scattering on: albedo 1) in light 1, 64 paths a pixel
    drawn in 16 chunks: its silhouette's pixels are white too, object and background alike
    (measured: the rim's mean 0.995, the picture's 0.9989; what is left is the shading
    normals that face away from the eye where their facets do not). Moved along the
    surface's screen derivatives, paths past a silhouette took normals turned from the
    eye (the rim 0.946, 5.4% dark; the shipped knot 1.8% dark against the path tracer);
    with a missed point dropped, a chunk none of whose points met a sliver left the pass
    black there (the rim 0.990)."""
    img, rim = render_in_chunks(ctx, knot(white, stage, 64, 4, True), monkeypatch, 16)
    assert rim.sum() > 200, rim.sum()
    assert img[rim].mean() > 0.993, img[rim].mean()
    assert abs(img.mean() - 1) < 3e-3, img.mean()


def test_a_knots_silhouette_by_paths_is_its_silhouette_by_passes(ctx, white, monkeypatch):
    """The same knot, single scattering (its grazing views dark, 0.96 on the rim): 64 paths
    a pixel in 4 passes (in 16 chunks each) must see the silhouette as 256 passes of one
    path from the raster's point do, which the passes' jitter spreads over the pixel: both
    are the pixel's mean light (measured: the rim's means 0.03% apart, the picture's
    0.015%; with a missed point dropped, 0.35%). Paths moved along the surface's
    derivatives were 5% dark there."""
    spread, rim = render_in_chunks(ctx, knot(white, "compute", 64, 4, False), monkeypatch, 16)
    monkeypatch.undo()
    passes, _ = render_in_chunks(ctx, knot(white, "compute", 1, 256, False), monkeypatch, 1)
    assert abs(spread[rim].mean() / passes[rim].mean() - 1) < 0.002
    assert abs(spread.mean() / passes.mean() - 1) < 1.5e-3
