"""The plan: what a scene needs is built, nothing else, and the picture does not change."""

import numpy as np
import pytest
from helpers import ROOT, run_vkenv

from vkenv import Renderer, scene_from_dict
from vkenv.images import write_png
from vkenv.plan import footprint_size

pytestmark = pytest.mark.vulkan


def scene(objects, env=None, render=None):
    return scene_from_dict(
        {
            "camera": {"eye": [0, 0.3, 3.2]},
            # 32 prefilter samples: what is built does not depend on them, the time does.
            "environment": {"source": "sky", "prefilter_samples": 32, **(env or {})},
            "render": {"width": 96, "height": 96, "samples": 1, **(render or {})},
            "objects": objects,
        }
    )


def built(ctx, sc, **options):
    """Labels of the objects a renderer created, and its picture."""
    before = set(ctx.live_objects())
    with Renderer(sc, context=ctx, **options) as r:
        made = set(ctx.live_objects()) - before
        img = r.render(), r.plan
    return made, img[0], img[1]


def has(made, text):
    return any(text in m for m in made)


CASES = {
    "one mirror sphere": ([{}], {}, {}),
    "lod 3, no skybox": ([{"material": {"model": "lod", "lod": 3}}], {"background": False}, {}),
    "flat mirror cube": ([{"shape": "cube", "material": {"model": "mirror"}}], {}, {}),
    "two objects": (
        [
            {"position": [-1, 0, 0], "scale": 0.6},
            {"shape": "knot", "position": [1, 0, 0], "scale": 0.5},
        ],
        {},
        {},
    ),
    "prefiltered": ([{"material": {"model": "prefiltered", "roughness": 0.5}}], {}, {}),
    "MSAA sphere": ([{}], {}, {"samples": 4}),
    "skybox alone, MSAA": ([], {}, {"samples": 4}),
}


@pytest.mark.parametrize("name", CASES)
def test_planned_render_equals_everything_on(ctx, name):
    objs, env, render = CASES[name]
    sc = scene(objs, env, render)
    planned_made, planned, _ = built(ctx, sc)
    full_made, full, _ = built(ctx, sc, everything=True)
    # Only unused work is dropped here (no resolution is lowered): the same bytes.
    assert np.array_equal(planned, full), name
    assert len(planned_made) <= len(full_made)


def test_depth_only_where_visibility_needs_it(ctx):
    one, _, p1 = built(ctx, scene([{}], {"background": False}))
    sky, _, p0 = built(ctx, scene([{}]))  # the skybox is kept off the sphere by the test
    two, _, p2 = built(ctx, scene(CASES["two objects"][0]))
    knot, _, p3 = built(ctx, scene([{"shape": "knot"}]))
    bare, _, p4 = built(ctx, scene([]))  # the sky alone: nothing to test it against
    assert not p4.depth and not has(bare, "'depth'")
    assert not p1.depth and not has(one, "'depth'")
    assert p0.depth and has(sky, "'depth'")
    assert p2.depth and has(two, "'depth'")
    assert p3.depth and has(knot, "'depth'")  # non-convex: it hides parts of itself


def test_mip_levels_only_as_far_as_materials_reach(ctx):
    made, _, plan = built(ctx, scene(*CASES["lod 3, no skybox"][:2]))
    assert plan.cube_levels == 4
    assert has(made, "'environment' 256x256x6 rgba8-srgb mips=4")
    made, _, plan = built(ctx, scene([{}]))  # a curved mirror reaches the last level
    assert has(made, "mips=9")
    made, _, plan = built(ctx, scene([{"shape": "cube"}]))
    # A flat mirror and the skybox at 96 px over 40 degrees: 256² texels are finer than
    # pixels (footprint 216²), so level 0 and 1 (+1 for trilinear, +1 margin).
    assert footprint_size(scene([{}])) == 216
    assert plan.cube_levels == 3 and has(made, "mips=3")


def test_prefilter_and_compute_only_when_a_material_reads_them(ctx):
    made, _, plan = built(ctx, scene([{}]))
    assert not plan.prefiltered and not has(made, "prefilter") and not has(made, ".comp")
    made, _, plan = built(ctx, scene(CASES["prefiltered"][0]))
    assert (plan.prefiltered and has(made, "PrefilteredCube")) or has(made, "'prefiltered'")
    made, _, _ = built(ctx, scene([{}]), everything=True)
    assert has(made, "'prefiltered'")


def test_no_float_cube_for_an_ldr_source_nor_float_target_for_png(ctx):
    made, _, _ = built(ctx, scene([{}]))
    assert not has(made, "rgba16f") and not has(made, "rgba32f")
    made, _, _ = built(ctx, scene([{}]), float_output=True)
    assert has(made, "'color' 96x96x1 rgba32f")


@pytest.mark.slow
def test_a_cube_finer_than_the_screen_is_made_smaller(ctx, tmp_path):
    rng = np.random.default_rng(4)
    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        write_png(tmp_path / f"{name}.png", rng.integers(0, 256, (512, 512, 3), np.uint8))
    sc = scene([{}], {"source": str(tmp_path / "{face}.png")})
    made, small, plan = built(ctx, sc)
    _, full, _ = built(ctx, sc, everything=True)
    assert plan.source_size == 512 and plan.cube_size == 256 and plan.base_level == 1
    assert has(made, "'environment' 256x256x6")
    assert any("smaller cube" in it.name for it in plan.items)
    # Level 0 of the 512² chain is finer than the pixels (footprint 216²): the implicit
    # level of detail mostly reads level 1 and below anyway; the same texels,
    # but lavapipe's level-of-detail fraction is computed against another base size and
    # rounds differently, and where it would have magnified (lod < 2) the smaller cube
    # reads its level 0 instead. Measured on noise faces (the worst case), 512² -> 256²:
    # max 14/255, mean 0.47/255, 81% of pixels equal (1024² -> 256²: 8, 0.23, 82%).
    # Bound: max 24, mean 0.75, 75% equal.
    d = np.abs(small[..., :3].astype(int) - full[..., :3].astype(int))
    assert d.max() <= 24 and d.mean() < 0.75, (d.max(), d.mean())
    assert (d.max(axis=-1) == 0).mean() > 0.75


def test_plan_command_lists_what_is_left_out(tmp_path):
    res = run_vkenv("plan", "--material", "lod", "--lod", "2", "--no-background")
    assert res.returncode == 0, res.stderr
    out = res.stdout
    assert "- GGX-prefiltered cube" in out and "no material reads it" in out
    assert "- skybox pass" in out and "+ depth buffer" in out  # the knot hides itself
    assert "total device memory" in out
    # the frame's passes, in order, with each resource they touch and its use
    passes = [line.split()[1] for line in out.splitlines() if line.startswith("    frame ")]
    assert passes == ["objects", "readback"], out
    assert (
        "frame objects              frame-uniforms (uniform), environment (sampled), "
        "light-list (storage-read), capture (uniform), material-records (storage-read), "
        "colour (colour), depth (depth)"
    ) in out


def test_the_frame_is_the_plans_passes_and_a_new_pass_joins_it(ctx):
    """The renderer builds exactly the passes the plan keeps, in its order; a pass of a
    tool's own (here one that draws nothing after the objects) is planned, ordered by
    what it declares and built without touching the renderer."""
    from vkenv.passes import PASSES, Item, Pass
    from vkenv.passes.base import Access
    from vkenv.prepare import prepare

    built = []

    class Marker(Pass):
        name = "marker"
        draws = True

        def uses(self, prepared):
            # after the objects, which write the depth it tests against
            return (Access("depth", "depth-test"), Access("colour", "colour"))

        def items(self, prepared):
            return [Item("marker pass", True, "a test's own pass")]

        def build(self, frame):
            built.append(frame.prepared.plan.passes)

    sc = scene([{}, {"shape": "cube", "position": [2, 0, 0]}])
    prepared = prepare(sc, passes=(*PASSES, Marker()))
    names = [p.name for p in prepared.plan.passes]
    assert names == [
        "environment",
        "light list",
        "frame blocks",
        "objects",
        "skybox",
        "marker",
        "readback",
    ]
    assert any(i.name == "marker pass" for i in prepared.plan.items)
    with Renderer(sc, context=ctx, prepared=prepared) as r:
        assert built == [prepared.plan.passes]
        assert "marker" in repr(r) and repr(r).startswith("<Renderer 'scene' ")
        assert r.info.passes[-1] == "copy colour -> readback"


MEMORY_CASES = {
    **CASES,
    "float output": ([{"material": {"model": "blend", "roughness": 0.3}}], {}, {}),
    "sun prefilter, HDR": (
        [{"material": {"model": "prefiltered", "roughness": 0.4}}],
        {"source": "sky-hdr", "prefilter": "sun", "prefilter_samples": 16},
        {},
    ),
    "lecture UNORM, MSAA, two objects": (
        CASES["two objects"][0],
        {},
        {"color": "lecture", "samples": 4},
    ),
    "big source, small image": ([{}], {"source": "axes", "size": 512}, {"width": 48, "height": 48}),
    "dynamic cube maps, 1 round": (CASES["two objects"][0], {}, {"bounces": 1, "probe_size": 16}),
    "dynamic cube maps, 3 rounds": (CASES["two objects"][0], {}, {"bounces": 3, "probe_size": 8}),
    "analytic spheres with dynamic maps": (
        CASES["two objects"][0],
        {},
        {"bounces": 1, "probe_size": 8, "spheres": "analytic", "samples": 4},
    ),
    "traced, BVH": (
        [{"shape": "knot", "segments": 64}, {"position": [2.5, 0, 0]}],
        {},
        {"reflections": "traced", "bounces": 2, "traversal": "bvh"},
    ),
    "traced, BVH, 4 passes summed": (
        [{"shape": "knot", "segments": 64}, {"position": [2.5, 0, 0]}],
        {},
        {"reflections": "traced", "bounces": 1, "traversal": "bvh", "accumulate": 4},
    ),
    "traced, BVH, analytic sphere alone but seen from inside": (
        [{"scale": 5.0}],
        {},
        {"reflections": "traced", "bounces": 2, "traversal": "bvh", "spheres": "analytic"},
    ),
    "pbr, analytic and mesh": (
        [
            {"material": {"model": "pbr", "roughness": 0.4}},
            {"shape": "torus", "position": [2.5, 0, 0], "material": {"model": "pbr"}},
        ],
        {"source": "sky-hdr", "prefilter": "sun"},
        {"spheres": "analytic", "samples": 4},
    ),
    "glTF asset with textures": (
        [{"mesh": str(ROOT / "assets" / "models" / "showcase.glb")}],
        {},
        {"width": 64, "height": 48},
    ),
    "dynamic prefiltered maps, 2 rounds, sun": (
        [{"material": {"model": "prefiltered", "roughness": 0.4}}, {"position": [2.5, 0, 0]}],
        {"source": "sky-hdr", "prefilter": "sun", "prefilter_samples": 16},
        {"bounces": 2, "probe_size": 16, "probe_samples": 4},
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("everything", [False, True], ids=["planned", "everything"])
@pytest.mark.parametrize("name", MEMORY_CASES)
def test_planned_memory_is_what_the_renderer_allocates(ctx, name, everything):
    """The plan's bytes and the live images' and buffers' bytes come from one function;
    this holds them equal on every scene, and the driver's allocations within its
    alignment padding of them (lavapipe: +0.27 % on a 256² cube, +0 on buffers)."""
    objs, env, render = MEMORY_CASES[name]
    # Few prefilter samples: the bytes do not depend on them, the time does.
    sc = scene(objs, {"prefilter_samples": 8, **env}, render)
    before, driver_before = ctx.content_bytes(), ctx.allocated_bytes()
    with Renderer(sc, context=ctx, everything=everything, float_output=name == "float output") as r:
        held = ctx.content_bytes() - before
        driver = ctx.allocated_bytes() - driver_before
        plan = r.plan
    assert held == plan.memory, (held, plan.memory)
    # Padding bound: 1 % plus 4 KiB per allocation (measured at most 0.3 % + 64 bytes).
    assert plan.memory <= driver <= plan.memory * 1.01 + 4096 * 16


def test_prefiltered_map_reads_without_seams_only_when_the_scene_says_so(ctx):
    """environment.seamless = false reaches the prefiltered map's sampler (it used to be
    seamless whatever the scene said): its lookups filter within a face."""
    objs = [{"material": {"model": "prefiltered", "roughness": 0.6}}]
    pictures = {}
    for seamless in (True, False):
        sc = scene(
            objs, {"source": "axes", "size": 32, "seamless": seamless, "prefilter_samples": 16}
        )
        with Renderer(sc, context=ctx) as r:
            assert r.prefiltered.sampler.seamless is seamless
            pictures[seamless] = r.render()[..., :3].astype(int)
    d = np.abs(pictures[True] - pictures[False]).max(axis=-1)
    # The six solid faces of `axes` meet along seams; per-face filtering clamps there
    # (measured: up to 60/255 apart).
    assert d.max() > 8


def test_the_frame_follows_the_plans_draw_order(ctx):
    """The objects first, the skybox last (depth-tested: only where no object is)."""
    for objs in ([{}], CASES["two objects"][0]):
        with Renderer(scene(objs), context=ctx) as r:
            draws = [p.split(":")[0].split()[1] for p in r.info.passes if "draw" in p]
            assert draws[0] == "mesh" and draws[-1] == "full-screen", r.info.passes
            assert r.info.passes[-1] == "copy colour -> readback"


@pytest.mark.parametrize(
    "objects, background, depth, order",
    [
        ([{}], True, True, ["objects", "skybox", "readback"]),
        ([{}], False, False, ["objects", "readback"]),
        ([{"shape": "cube"}], True, True, ["objects", "skybox", "readback"]),
        ([{"shape": "knot"}], False, True, ["objects", "readback"]),
    ],
)
def test_the_sky_is_drawn_after_the_objects_where_they_are_not(objects, background, depth,
                                                               order):  # fmt: skip
    """One convex object keeps a depth buffer when there is a skybox, so the sky (drawn
    last, depth-tested: it reads the depth the objects write) is never shaded under the
    object; with no sky it needs none."""
    from vkenv.prepare import prepare

    p = prepare(scene(objects, {"background": background})).plan
    assert p.depth is depth
    assert [q.name for q in p.passes if q.stage == "frame"] == order
    assert [q.name for q in p.passes if q.stage == "build"] == [
        "environment",
        "light list",
        "frame blocks",
    ]


def test_the_light_list_is_compiled_in_only_where_the_sun_can_be_split_off():
    """reflect.frag's LIGHTS constant: 1 for a prefiltered material with
    environment.prefilter = "sun", else 0 (the code left in cost lavapipe 13x the frame)."""
    from vkenv.prepare import prepare

    pre = [{"material": {"model": "prefiltered", "roughness": 0.4}}]
    fis = prepare(scene(pre)).objects[0].constants
    sun = prepare(scene(pre, {"source": "sky-hdr", "prefilter": "sun"})).objects[0].constants
    assert fis._replace(tonemap=0) == (4, 0, 16, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0) and sun.lights == 1
    mirror = prepare(scene([{}])).objects[0].constants
    assert mirror.lights == 0 and mirror.boxed == 0  # no light list, no box_project


@pytest.mark.parametrize(
    "env, render, boxed",
    [
        ({}, {}, False),
        ({"box_min": [-4, -1, -4], "box_max": [4, 3, 4]}, {}, True),
        ({}, {"bounces": 1, "probe_box": "bounds"}, True),
        ({}, {"bounces": 1}, False),  # distant maps of a distant environment
        ({}, {"probe_box": "bounds"}, False),  # no dynamic maps to read in it
    ],
)
def test_box_project_is_compiled_in_only_where_a_lookup_is_box_projected(env, render, boxed):
    from vkenv.prepare import prepare

    two = [{}, {"shape": "cube", "position": [2, 0, 0]}]
    p = prepare(scene(two, env, render))
    assert all(o.constants.boxed == int(boxed) for o in p.objects)


@pytest.mark.vulkan
def test_the_plan_says_how_many_lights_the_split_makes(ctx):
    """`vkenv plan` said "up to 65536" bright texels; now what the split makes of the
    environment: for faces on the host the same count the renderer's split gives."""
    from dataclasses import replace

    from vkenv import Renderer, default_scene

    sc = default_scene()
    env = replace(sc.environment, source="studio", size=64, prefilter="sun")
    rough = [replace(o.material, model="prefiltered", roughness=0.3) for o in sc.objects]
    objs = tuple(replace(o, material=m) for o, m in zip(sc.objects, rough, strict=True))
    sc = replace(sc, environment=env, objects=objs)
    sc = replace(sc, render=replace(sc.render, width=32, height=24))
    with Renderer(sc, context=ctx) as r:
        item = next(i for i in r.plan.items if i.name.startswith("light list"))
        split = r.prefiltered.sun_split
    assert f"here {split.describe()}" in item.why, (item.why, split.describe())
    assert split.left > 0 and "larger bright areas left" in item.why


@pytest.mark.parametrize("spheres", ["mesh", "analytic"])
def test_planned_acceleration_structures_are_within_a_few_percent(ctx, spheres):
    """Ray queries' structures are the driver's size (the plan estimates them per
    triangle and instance): the plan holds the whole within 3% of what is held."""
    if not ctx.info.ray_query:
        pytest.skip("the device has no ray queries (VK_KHR_ray_query)")
    objs = [{"shape": "knot", "segments": 128}, {"position": [2.5, 0, 0]}]
    render = {"reflections": "traced", "bounces": 1, "traversal": "ray-query", "spheres": spheres}
    sc = scene(objs, {}, render)
    before = ctx.content_bytes()
    with Renderer(sc, context=ctx) as r:
        held = ctx.content_bytes() - before
        assert r.info.traversal == "ray-query"
        assert abs(held - r.plan.memory) <= 0.03 * r.plan.memory, (held, r.plan.memory)
