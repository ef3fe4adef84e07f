"""The memory budget: each big input is estimated and refused, naming its field and the
estimate, before anything big is allocated (tracemalloc sees the refusal's peak)."""

import tracemalloc

import numpy as np
import pytest
from helpers import run_vkenv

from vkenv import budget, geometry
from vkenv.environment import procedural_faces
from vkenv.errors import MemoryBudgetError
from vkenv.images import read_image, write_float, write_png


@pytest.mark.parametrize(
    ("text", "whole", "want"),
    [
        ("1000", 0, 1000),
        ("512M", 0, 512 * 2**20),
        ("1.5G", 0, int(1.5 * 2**30)),
        ("2GiB", 0, 2 * 2**30),
        ("8k", 0, 8192),
        ("25%", 4000, 1000),
    ],
)
def test_sizes(text, whole, want):
    assert budget.parse_size(text, whole, "x") == want


@pytest.mark.parametrize("text", ["", "ten", "-5M", "0", "5%B", "1e3"])
def test_bad_sizes(text):
    with pytest.raises(MemoryBudgetError, match="x: "):
        budget.parse_size(text, 100, "x")


def test_the_default_is_half_the_available_memory(monkeypatch):
    monkeypatch.delenv(budget.HOST_ENV, raising=False)
    size, source = budget.host_budget()
    assert size == budget.available_bytes() // 2 and "half" in source


def _refused(monkeypatch, limit, match, work):
    """``work()`` under a budget of ``limit``: refused with ``match``, having allocated
    under 16 MiB on the way."""
    monkeypatch.setenv(budget.HOST_ENV, limit)
    tracemalloc.start()
    try:
        with pytest.raises(MemoryBudgetError, match=match):
            work()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 * 2**20, f"{peak / 2**20:.0f} MiB allocated before the refusal"


def test_a_procedural_sky_too_big(monkeypatch):
    _refused(
        monkeypatch,
        "200M",
        r"environment.size: a 4096² procedural sky needs about \d+ MiB .* budget of 200 MiB",
        lambda: procedural_faces("sky-hdr", 4096),
    )


def test_a_tessellation_too_fine(monkeypatch):
    _refused(
        monkeypatch,
        "500M",
        r"objects.segments: a sphere of 4096 segments \(16.8M triangles\)",
        lambda: geometry.builtin("sphere", 4096),
    )


def test_a_traced_scene_of_too_many_triangles(monkeypatch):
    """5.1 M traced triangles under a 2G budget rendered at 2.93 GiB: the rays' structures
    (515 bytes a triangle, measured) were never counted; the meshes alone were under it."""
    from dataclasses import replace

    from vkenv.prepare import prepare
    from vkenv.scene import RenderSettings, Scene, SceneObject

    objects = (
        SceneObject(shape="sphere", segments=400, position=(-1.1, 0, 0)),
        SceneObject(shape="sphere", position=(1.1, 0, 0)),
    )
    scene = Scene(objects=objects, render=RenderSettings(reflections="traced", bounces=1))
    monkeypatch.setenv(budget.HOST_ENV, "64M")
    tracemalloc.start()
    try:
        with pytest.raises(MemoryBudgetError, match=r"traced: rays through 0.1[0-9]M triangles"):
            prepare(scene)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    monkeypatch.setenv(budget.HOST_ENV, "512M")
    tracemalloc.start()
    try:  # the same meshes with no ray traced
        maps = prepare(replace(scene, render=RenderSettings(reflections="maps")))
        base = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert maps.trace is None
    # refused with the meshes made (within their own budget), before any of the rays'
    # structures (another 90 MiB)
    assert peak < base + 16 * 2**20, (peak, base)
    monkeypatch.setenv(budget.HOST_ENV, "512M")
    assert prepare(scene).trace is not None  # the same scene within a larger budget


def test_a_mesh_file_too_big(monkeypatch, tmp_path):
    path = geometry.write_obj(geometry.torus(segments=96, sides=48), tmp_path / "t.obj")
    _refused(
        monkeypatch,
        "1M",
        rf"{path}: a [.0-9]+ MiB mesh file needs about \d+ MiB",
        lambda: geometry.load_mesh(path),
    )


def test_images_too_big_to_decode(monkeypatch, tmp_path):
    """The size comes from the header: a flat 4096x2048 picture is a small file."""
    png, exr = tmp_path / "big.png", tmp_path / "big.exr"
    write_png(png, np.zeros((2048, 4096, 3), np.uint8))
    write_float(exr, np.zeros((2048, 4096, 3), np.float32))
    for path in (png, exr):
        _refused(
            monkeypatch, "64M", rf"{path}: decoding a 4096x2048 image", lambda p=path: read_image(p)
        )


def test_a_picture_too_big(monkeypatch):
    from vkenv import Renderer
    from vkenv.scenefile import scene_from_dict

    scene = scene_from_dict({"render": {"width": 8192, "height": 8192, "samples": 1}})
    monkeypatch.setenv(budget.HOST_ENV, "1G")
    with pytest.raises(MemoryBudgetError, match=r"render.width x render.height: a 8192x8192"):
        Renderer(scene)


@pytest.mark.vulkan
def test_the_command_line_refuses_with_one_line(tmp_path):
    res = run_vkenv(
        "render", "--env-size", "4096", "--memory-budget", "100M", "-o", tmp_path / "x.png"
    )
    assert res.returncode == 1
    assert res.stderr.count("\n") == 1 and "environment.size: a 4096² procedural sky" in res.stderr
    assert not list(tmp_path.iterdir())
    res = run_vkenv("render", "--memory-budget", "lots", "-o", tmp_path / "x.png")
    assert res.returncode == 1 and "--memory-budget: 'lots' is not a size" in res.stderr


def test_the_device_budget_is_its_share_of_the_largest_heap(monkeypatch):
    """Half the heap by default; VKENV_DEVICE_BUDGET as bytes or a share of the heap (not
    of the host's memory). Nothing held the share before."""
    from vkenv.budget import DEVICE_ENV, device_budget

    monkeypatch.delenv(DEVICE_ENV, raising=False)
    assert device_budget(8 * 2**30) == (4 * 2**30, "half the device's largest heap")
    monkeypatch.setenv(DEVICE_ENV, "25%")
    assert device_budget(8 * 2**30)[0] == 2 * 2**30
    monkeypatch.setenv(DEVICE_ENV, "300M")
    assert device_budget(8 * 2**30)[0] == 300 * 2**20


@pytest.mark.vulkan
def test_a_target_over_the_devices_share_is_refused_before_allocation(ctx, monkeypatch):
    """A heap of 1.5 times what the picture's target needs: refused under the default half
    (nothing left allocated), made under a 100% share."""
    from dataclasses import replace

    from vkenv import Renderer, default_scene
    from vkenv.budget import DEVICE_ENV
    from vkenv.errors import GpuError

    scene = default_scene()
    # a target far bigger than the cube, so the cube's own check passes on the same heap
    scene = replace(scene, render=replace(scene.render, width=2048, height=1536, samples=1))
    with Renderer(scene, context=ctx) as r:
        need = r.plan.target_bytes
    monkeypatch.setattr(ctx, "largest_heap", lambda: int(need * 1.5))
    before = ctx.content_bytes()
    monkeypatch.delenv(DEVICE_ENV, raising=False)
    with pytest.raises(GpuError, match="half the device's largest heap"):
        Renderer(scene, context=ctx)
    assert ctx.content_bytes() == before
    monkeypatch.setenv(DEVICE_ENV, "100%")
    Renderer(scene, context=ctx).close()
