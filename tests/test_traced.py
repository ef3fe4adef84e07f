"""Traced reflections (render.reflections = "traced"): which objects trace and what can be
hit, the picture against an independent CPU tracer, the two traversals against each
other, and the edges: scales, grazing rays, many bounces between mirrors, the inside of a
closed mirror, noise against samples."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
from helpers import ROOT, run_vkenv
from helpers import interior as inside
from reference_trace import reference_mirrors

from vkenv import default_scene, geometry
from vkenv.bvh import build_bvh, scene_bvh
from vkenv.errors import SceneError
from vkenv.materials import Material
from vkenv.prepare import prepare
from vkenv.renderer import Renderer
from vkenv.scene import Camera, Environment, RenderSettings, Scene, SceneObject
from vkenv.trace import convex


def traced(scene: Scene, **render) -> Scene:
    settings = {"reflections": "traced", "bounces": 1, "samples": 1, **render}
    return replace(scene, render=replace(scene.render, **settings))


def small_default(width: int = 64, height: int = 48, mirrors: bool = False) -> Scene:
    """The default scene, small and coarsely tessellated (the CPU reference is brute
    force), its objects mirrors of their Kr where ``mirrors``."""
    sc = default_scene()
    objs = []
    for o in sc.objects:
        o = replace(o, segments=48 if o.shape == "knot" else 24)
        if mirrors:
            o = replace(o, material=Material(model="mirror", kr=o.material.kr))
        objs.append(o)
    r = replace(sc.render, width=width, height=height, samples=1)
    return replace(sc, objects=tuple(objs), render=r)


def interior(shown: np.ndarray) -> np.ndarray:
    """Pixels showing a surface whose four neighbours show one too (no silhouette)."""
    return inside(shown >= 0)


def needs_ray_query(ctx) -> None:
    if not ctx.info.ray_query:
        pytest.skip("the device has no ray queries (VK_KHR_ray_query)")


# -- which objects trace --------------------------------------------------------------


def test_convexity_of_shapes_and_broken_ones():
    assert convex(geometry.builtin("sphere", None))
    assert convex(geometry.builtin("sphere", 7))
    assert convex(geometry.builtin("cube", None))
    assert not convex(geometry.builtin("knot", None))
    assert not convex(geometry.builtin("torus", None))
    m = geometry.builtin("sphere", None)
    dented = m.positions.copy()
    dented[100] *= 0.9  # one vertex pushed in: a dimple the sphere can see
    assert not convex(geometry.Mesh(dented, m.normals, m.indices, "dented"))
    half = geometry.Mesh(m.positions, m.normals, m.indices[: len(m.indices) // 2], "open")
    assert not convex(half)  # open: its inside sees itself
    two = geometry.Mesh(
        np.concatenate([m.positions, m.positions + 3]),
        np.concatenate([m.normals, m.normals]),
        np.concatenate([m.indices, m.indices + len(m.positions)]),
        "two",
    )
    assert not convex(two)  # two convex pieces see each other


def one(shape: str, **more) -> Scene:
    obj = SceneObject(shape=shape, material=Material(model="mirror"), **more)
    return Scene(objects=(obj,), render=RenderSettings(reflections="traced", bounces=1))


def test_the_plan_traces_only_objects_that_can_see_another_or_themselves():
    lone = prepare(one("sphere"))
    assert lone.trace is None and not lone.traced.traced
    assert "trace" not in [p.name for p in lone.plan.passes]
    assert "one convex object" in lone.traced.why
    assert [o.technique for o in lone.objects] == ["environment"]
    knot = prepare(one("knot"))
    assert knot.traced.traced == (0,) and knot.traced.hittable == (0,)
    assert "object 0 can see itself" in knot.traced.why
    both = prepare(traced(default_scene()))
    assert both.traced.traced == (0, 1) and both.traced.hittable == (0, 1)
    assert [o.technique for o in both.objects] == ["traced", "traced"]
    assert [p.variant.stage("frag") for p in both.objects] == ["reflect.traced.frag"] * 2
    # the mesh sphere's triangles and the knot's are what rays can hit
    n = sum(len(both.meshes[p.mesh_key].indices) for p in both.objects)
    assert both.trace.triangle_count == n
    maps = prepare(default_scene())
    assert maps.trace is None and "reflections = maps" in maps.traced.why


def test_an_analytic_sphere_is_hit_as_a_sphere_not_as_triangles():
    sc = traced(default_scene(), spheres="analytic")
    p = prepare(sc)
    assert p.trace.spheres == (0,) and p.trace.count[0] == 0
    assert p.objects[0].variant.stage("frag") == "reflect.analytic.traced.frag"


def test_plan_names_the_traced_objects_and_the_structures(tmp_path):
    res = run_vkenv("plan", "--reflections", "traced", "--bounces", "2", validation=False)
    assert res.returncode == 0, res.stderr
    assert "traced reflections: objects 0, 1" in res.stdout
    assert "scene for rays:" in res.stdout
    lone = tmp_path / "lone.toml"
    lone.write_text(
        '[render]\nreflections = "traced"\nbounces = 1\n[[objects]]\nshape = "sphere"\n'
    )
    res = run_vkenv("plan", str(lone), validation=False)
    assert res.returncode == 0, res.stderr
    assert "one convex object" in res.stdout


@pytest.mark.parametrize(
    "settings, field",
    [
        ({"bounces": 5}, "bounces"),
        ({"reflections": "traced", "bounces": 0}, "bounces"),
        ({"accumulate": 4}, "accumulate"),
        ({"reflections": "traced", "bounces": 1, "trace_samples": 0}, "trace_samples"),
        ({"reflections": "traced", "bounces": 17}, "bounces"),
    ],
)
def test_bad_trace_settings_are_refused_naming_the_field(settings, field):
    with pytest.raises(SceneError, match=field):
        RenderSettings(**settings)


# -- the BVH ----------------------------------------------------------------------------


def test_every_bvh_box_holds_what_is_below_it():
    rng = np.random.default_rng(3)
    tri = (rng.random((5000, 1, 3)) + 0.02 * rng.standard_normal((5000, 3, 3))).astype(np.float32)
    b = build_bvh(tri)
    count = b.nodes[:, 1, 3].view(np.uint32)
    ref = b.nodes[:, 0, 3].view(np.uint32)
    assert count.sum() == len(tri) and sorted(b.order) == list(range(len(tri)))
    for k in np.nonzero(count)[0]:
        t = tri[b.order[ref[k] : ref[k] + count[k]]]
        assert (t.min(axis=(0, 1)) >= b.nodes[k, 0, :3]).all()
        assert (t.max(axis=(0, 1)) <= b.nodes[k, 1, :3]).all()
    inner = np.nonzero(count == 0)[0]
    for c in (ref[inner], ref[inner] + 1):
        assert (b.nodes[c, 0, :3] >= b.nodes[inner, 0, :3]).all()
        assert (b.nodes[c, 1, :3] <= b.nodes[inner, 1, :3]).all()


def _sah_cost(b) -> float:
    """The tree's expected cost a ray (the surface area heuristic): each inner node's box
    area, each leaf's times its triangles, over the root's."""
    from vkenv.bvh import _half_area

    area = _half_area(b.nodes[:, 0, :3].astype(np.float64), b.nodes[:, 1, :3].astype(np.float64))
    count = b.nodes[:, 1, 3].view(np.uint32)
    return float((area * np.where(count == 0, 1, count)).sum() / area[0])


def _uneven(n: int = 20000) -> np.ndarray:
    """A floor of two big triangles and a dense blob in one corner of it: halving the
    Morton order cuts the blob, not the floor off."""
    rng = np.random.default_rng(5)
    floor = np.array(
        [[[-10, 0, -10], [10, 0, -10], [10, 0, 10]], [[-10, 0, -10], [10, 0, 10], [-10, 0, 10]]]
    )
    blob = 0.2 * rng.random((n, 1, 3)) + 0.01 * rng.standard_normal((n, 3, 3)) + [8, 0, 8]
    return np.concatenate([floor, blob]).astype(np.float32)


def test_the_bvh_splits_where_the_surface_area_heuristic_is_least(monkeypatch):
    """Against halving the same order (SAH_CHUNKS too big to be used): on the uneven
    scene the tree's expected cost is under 0.6 of the halved one's, on a smooth mesh
    lower too; every box still holds what is below it."""
    from vkenv import bvh

    tri = _uneven()
    sah = build_bvh(tri)
    knot = prepare(traced(small_default())).trace
    first, count = knot.first[1], knot.count[1]
    mesh = knot.triangles[first : first + count, :3, :3]
    smooth = build_bvh(mesh)
    monkeypatch.setattr(bvh, "SAH_CHUNKS", 1 << 30)
    halved, smooth_halved = build_bvh(tri), build_bvh(mesh)
    assert _sah_cost(sah) < 0.6 * _sah_cost(halved)
    assert _sah_cost(smooth) < 0.95 * _sah_cost(smooth_halved)
    count_ = sah.nodes[:, 1, 3].view(np.uint32)
    ref = sah.nodes[:, 0, 3].view(np.uint32)
    for k in np.nonzero(count_)[0][::97]:
        t = tri[sah.order[ref[k] : ref[k] + count_[k]]]
        assert (t.min(axis=(0, 1)) >= sah.nodes[k, 0, :3]).all()
        assert (t.max(axis=(0, 1)) <= sah.nodes[k, 1, :3]).all()


def test_each_cut_is_the_cheapest_chunk_boundary():
    """`_cuts` against a brute force (each chunk boundary's two sides' boxes from their
    triangles, area times count): several ranges of one level at once, of random boxes
    with an outlier far off at each range's end, the last range ending with the array."""
    from vkenv.bvh import SAH_CHUNKS, _cuts, _half_area

    rng = np.random.default_rng(7)
    sizes = [40, 64, 33, 100, 77]
    lo = rng.random((sum(sizes), 3)).astype(np.float32)
    ends = np.cumsum(sizes)
    starts = ends - sizes
    lo[ends - 1] += 1000.0 * rng.random((len(sizes), 3)).astype(np.float32)
    hi = lo + 0.05
    past = np.concatenate([lo, lo[-1:]]), np.concatenate([hi, hi[-1:]])
    got = _cuts(*past, starts, ends, 0, 4)
    for s, e, m in zip(starts, ends, got, strict=True):
        cuts = [s + ((e - s) * k) // SAH_CHUNKS for k in range(1, SAH_CHUNKS)]
        cost = [
            _half_area(lo[s:c].min(0), hi[s:c].max(0)) * (c - s)
            + _half_area(lo[c:e].min(0), hi[c:e].max(0)) * (e - c)
            for c in cuts
        ]
        assert m == cuts[int(np.argmin(cost))], (s, e, m, cuts)


def _depth(b) -> int:
    """The deepest leaf's level (the root's is 0)."""
    count = b.nodes[:, 1, 3].view(np.uint32)
    ref = b.nodes[:, 0, 3].view(np.uint32)
    level = np.zeros(len(b.nodes), int)
    for k in range(len(b.nodes)):  # children follow their parents (level by level)
        if count[k] == 0:
            level[ref[k] : ref[k] + 2] = level[k] + 1
    return int(level.max())


def test_no_bvh_is_deeper_than_the_shaders_stack():
    """The traversal stack (trace_bvh.glsl STACK) holds one entry a level: every tree
    stays within `MAX_DEPTH`, however the heuristic would cut: 100 k identical triangles
    (every cut costs the same: halved), random ones of two sizes a hundred times apart,
    and a line of triangles whose size and spacing grow geometrically (34 and 45 levels
    deep where the heuristic cuts at every depth)."""
    from vkenv.bvh import MAX_DEPTH

    glsl = (ROOT / "shaders" / "glsl" / "trace_bvh.glsl").read_text()
    assert f"const int STACK = {MAX_DEPTH};" in glsl
    rng = np.random.default_rng(2)
    t = 100_000
    corners = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    same = np.broadcast_to(corners, (t, 3, 3))
    scale = np.where(rng.random((t, 1, 1)) < 0.5, 1.0, 100.0)
    scattered = (rng.random((t, 3, 3)) * scale).astype(np.float32)
    grow = np.exp(np.linspace(0.0, 80.0, t))[:, None, None]
    line = (grow * [1, 0, 0] + grow * corners).astype(np.float32)
    depths = [_depth(build_bvh(np.ascontiguousarray(x))) for x in (same, scattered, line)]
    assert max(depths) <= MAX_DEPTH, depths
    assert depths[0] <= 15, depths  # identical triangles: log2(t / 4) rounded up, halved


@pytest.mark.parametrize("shape", ["random", "uneven", "line"])
def test_the_plan_reserves_every_node_the_bvh_can_have(shape):
    """Over every size from 1 to 300 and a few big ones, of scattered, uneven and collinear
    triangles: the tree has at most `node_count` nodes, every leaf but a lone root holds
    two to LEAF_TRIANGLES triangles, and each triangle is in one leaf; `scene_bvh` fills
    its buffer to the count the plan reserves."""
    from vkenv.bvh import LEAF_TRIANGLES, node_count

    rng = np.random.default_rng(11)
    for t in [*range(1, 301), 1000, 4097, 20011]:
        if shape == "random":
            tri = rng.random((t, 1, 3)) + 0.05 * rng.standard_normal((t, 3, 3))
        elif shape == "uneven":
            tri = _uneven(t)[:t]
        else:  # every centroid on one line, many the same
            tri = np.repeat(np.arange(t // 3 + 1, dtype=float), 3)[:t, None, None] * [1, 0, 0]
            tri = tri + np.array([[0, 0, 0], [0, 1, 0], [0, 0, 1]])
        b = build_bvh(np.asarray(tri, np.float32).reshape(t, 3, 3))
        count = b.nodes[:, 1, 3].view(np.uint32)
        assert len(b.nodes) <= node_count(t), t
        leaves = count[count > 0]
        assert leaves.sum() == t and sorted(b.order) == list(range(t)), t
        if t > 1:
            assert leaves.min() >= 2 and leaves.max() <= LEAF_TRIANGLES, t
    p = prepare(traced(small_default()))
    s = scene_bvh(p.trace, p.traced.hittable)
    meshes = [i for i in p.traced.hittable if i not in p.trace.spheres]
    assert len(s.nodes) == sum(node_count(p.trace.count[i]) for i in meshes)


def test_the_scene_bvh_keeps_each_objects_tree_apart():
    p = prepare(traced(small_default()))
    s = scene_bvh(p.trace, p.traced.hittable)
    assert s.parts[0, 0] == 2 and list(s.parts[1:, 0]) == [0, 1]
    for row, i in zip(s.parts[1:], (0, 1), strict=True):
        root = int(row[1])
        first, count = p.trace.first[i], p.trace.count[i]
        corners = p.trace.triangles[first : first + count, :3, :3]
        assert np.allclose(s.nodes[root, 0, :3], corners.min(axis=(0, 1)))
        assert np.allclose(s.nodes[root, 1, :3], corners.max(axis=(0, 1)))
    # every leaf entry names a triangle of its own object
    owner = p.trace.triangles[s.leaves, 0, 3].view(np.uint32)
    assert sorted(np.unique(owner)) == [0, 1]


# -- the picture ------------------------------------------------------------------------


def turned_dim_hdr(scene: Scene) -> Scene:
    env = replace(
        scene.environment, source="studio", rotation=(0.0, 75.0, 0.0), intensity=0.3, mirror=True
    )
    return replace(scene, environment=env)


# (variant, bounces): what each pixel's error may be against the CPU tracer. Pixel centres
# meet the same triangles on both; what differs is rounding (of the reflected vector, and
# the sampler's against float64 bilinear), which sharp edges of the environment (the sky's
# checker floor; the studio's one-texel bulb, 10^5 times the walls) make large at a few
# pixels. Elsewhere the two agree to a few tenths of a percent (smooth studio walls: 0.03%
# at the median, 0.07% at the 95th percentile).
CPU_CASES = {
    ("sky", 1): {"median": 0.005, "over 10%": 0.10, "total": 0.03},
    ("sky", 3): {"median": 0.005, "over 10%": 0.10, "total": 0.03},
    ("studio turned dimmed mirrored", 2): {"median": 0.002, "95%": 0.01, "over 10%": 0.03},
    ("facing mirrors", 3): {"median": 0.005, "over 10%": 0.10, "total": 0.03},
    ("room", 2): {"median": 0.005, "over 10%": 0.10, "total": 0.03},
}


def room_mirrors() -> Scene:
    """The two facing mirrors (`facing_mirrors`) inside the room of
    assets/scenes/room.toml (box-projected), larger: each bounce's lookup is made from
    where that ray leaves its surface."""
    from vkenv import load_scene
    from vkenv.environment import assets_dir

    room = load_scene(assets_dir() / "scenes" / "room.toml")
    sc = facing_mirrors()
    return replace(
        sc, environment=room.environment, render=replace(sc.render, width=128, height=96)
    )


def facing_mirrors() -> Scene:
    """Two convex mirrors facing each other (assets/scenes/facing-mirrors.toml, small):
    each sees the other, neither itself."""
    from vkenv import load_scene
    from vkenv.environment import assets_dir

    sc = load_scene(assets_dir() / "scenes" / "facing-mirrors.toml")
    objs = tuple(replace(o, segments=24) for o in sc.objects)
    return replace(sc, objects=objs, render=replace(sc.render, width=64, height=48, samples=1))


@pytest.mark.slow
@pytest.mark.parametrize("traversal", ["bvh", "ray-query"])
@pytest.mark.parametrize("variant, bounces", list(CPU_CASES))
def test_traced_mirrors_match_an_independent_cpu_tracer(ctx, traversal, variant, bounces):
    if traversal == "ray-query":
        needs_ray_query(ctx)
    cases = {"facing mirrors": facing_mirrors, "room": room_mirrors}
    sc = cases.get(variant, lambda: small_default(mirrors=True))()
    if variant.startswith("studio"):
        sc = turned_dim_hdr(sc)
    sc = traced(sc, bounces=bounces, traversal=traversal)
    p = prepare(sc, float_output=True)
    ref, shown = reference_mirrors(p, bounces)
    with Renderer(sc, context=ctx, float_output=True, prepared=p) as r:
        img = r.render()[..., :3]
    inner = interior(shown)
    assert inner.sum() > 500
    rel = np.abs(img - ref).sum(-1)[inner] / np.maximum(ref.sum(-1)[inner], 1e-9)
    got = {
        "median": np.median(rel),
        "95%": np.percentile(rel, 95),
        "over 10%": (rel > 0.1).mean(),
        "total": np.abs(img - ref)[inner].sum() / ref[inner].sum(),
    }
    for key, limit in CPU_CASES[variant, bounces].items():
        assert got[key] < limit, (key, got)


@pytest.mark.slow
def test_in_a_room_every_bounce_looks_up_the_box_from_its_own_surface(ctx):
    """Traced mirrors in a box-projected room, the pixels whose path meets a second
    mirror before it leaves: their lookup starts from that mirror's surface. Taken from
    the first surface instead (a mutant in tools/mutate.py), the whole picture's figures
    stayed within the CPU test's bounds: these pixels are few."""
    sc = traced(room_mirrors(), bounces=2, traversal="bvh")
    p = prepare(sc, float_output=True)
    ref, shown, met = reference_mirrors(p, 2, hops=True)
    with Renderer(sc, context=ctx, float_output=True, prepared=p) as r:
        img = r.render()[..., :3]
    inner = interior(shown) & (met == 2)
    assert inner.sum() > 100
    rel = np.abs(img - ref).sum(-1)[inner] / np.maximum(ref.sum(-1)[inner], 1e-9)
    assert np.median(rel) < 0.01 and (rel > 0.1).mean() < 0.03, (np.median(rel), (rel > 0.1).mean())


def test_both_traversals_give_the_same_picture(ctx):
    needs_ray_query(ctx)
    sc = traced(small_default(96, 72), bounces=2, trace_samples=4)
    pictures = []
    for kind in ("bvh", "ray-query"):
        with Renderer(replace(sc, render=replace(sc.render, traversal=kind)), context=ctx,
                      float_output=True) as r:  # fmt: skip
            pictures.append(r.render()[..., :3])
    d = np.abs(pictures[0] - pictures[1])
    assert np.isfinite(pictures[0]).all()
    # the same samples meet the same hits; at most a ray on an edge goes the other way
    assert d.mean() < 1e-3 and (d.max(-1) > 0.02).mean() < 0.002, (d.mean(), d.max())


def test_ray_query_asked_of_a_device_without_is_refused(ctx, monkeypatch):
    from vkenv.errors import GpuError

    monkeypatch.setattr(type(ctx.info), "ray_query", property(lambda self: False), raising=False)
    sc = traced(small_default(), traversal="ray-query")
    with pytest.raises(GpuError, match="no VK_KHR_ray_query"):
        Renderer(sc, context=ctx)


def test_a_scene_with_nothing_to_trace_renders_as_with_maps(ctx):
    sc = one("sphere")
    sc = replace(sc, render=replace(sc.render, width=64, height=48))
    with Renderer(sc, context=ctx) as r:
        a = r.render()
    plain = replace(sc, render=replace(sc.render, reflections="maps", bounces=0))
    with Renderer(plain, context=ctx) as r:
        b = r.render()
    assert np.array_equal(a, b)


def test_traced_frames_are_the_same_bytes(ctx):
    sc = traced(small_default(), bounces=2, trace_samples=2)
    with Renderer(sc, context=ctx) as r:
        a, b = r.render(), r.render()
    assert np.array_equal(a, b)


# -- the edges --------------------------------------------------------------------------


def scaled(scene: Scene, s: float) -> Scene:
    cam = scene.camera
    camera = replace(
        cam,
        eye=tuple(s * v for v in cam.eye),
        target=tuple(s * v for v in cam.target),
        near=cam.near * s,
        far=cam.far * s if np.isfinite(cam.far) else cam.far,
    )
    objs = tuple(
        replace(o, position=tuple(s * v for v in o.position), scale=tuple(s * v for v in o.scale))
        for o in scene.objects
    )
    return replace(scene, camera=camera, objects=objs)


@pytest.mark.parametrize("scale", [1e-4, 1e-2, 1e2, 1e4])
def test_a_ray_never_meets_the_surface_it_leaves_at_any_scale(ctx, scale):
    """The whole scene scaled: the picture is the same (a distant environment), so no
    ray hits its own surface (acne darkens) and none slips through a neighbour."""
    sc = traced(small_default(96, 72, mirrors=True), bounces=3)
    with Renderer(sc, context=ctx, float_output=True) as r:
        base = r.render()[..., :3]
    with Renderer(scaled(sc, scale), context=ctx, float_output=True) as r:
        img = r.render()[..., :3]
    d = np.abs(img - base).sum(-1)
    assert np.abs(img - base).sum() / base.sum() < 0.01
    assert (d > 0.05).mean() < 0.003, (d > 0.05).mean()


def test_mirrors_facing_each_other_stay_bounded_however_many_bounces(ctx):
    """Two white mirrors (Kr 1) face each other, 16 bounces: light is only passed on,
    never made, so no pixel is brighter than the brightest of the environment."""
    sc = Scene(
        camera=Camera(eye=(0.0, 0.3, 3.0), target=(0.0, 0.0, 0.0)),
        environment=Environment(source="sky-hdr"),
        objects=(
            SceneObject(
                shape="sphere",
                position=(-1.0, 0, 0),
                scale=(0.9, 0.9, 0.9),
                material=Material(model="mirror", kr=(1.0, 1.0, 1.0)),
            ),
            SceneObject(
                shape="cube",
                position=(1.0, 0, 0),
                rotation=(0, 45, 0),
                scale=(1.0, 1.0, 1.0),
                material=Material(model="mirror", kr=(1.0, 1.0, 1.0)),
            ),
        ),
        render=RenderSettings(width=64, height=48, reflections="traced", bounces=16),
    )
    faces = prepare(sc, float_output=True).environment.data.faces
    brightest = float(faces[..., :3].max())
    for bounces in (1, 4, 16):
        s = replace(sc, render=replace(sc.render, bounces=bounces))
        with Renderer(s, context=ctx, float_output=True) as r:
            img = r.render()[..., :3]
        assert np.isfinite(img).all()
        assert img.max() <= brightest * 1.001, (bounces, img.max(), brightest)


def test_inside_a_closed_mirror_and_at_grazing_angles_every_pixel_is_finite(ctx):
    inside = Scene(
        camera=Camera(eye=(0.0, 0.0, 0.2), target=(0.3, 0.1, -1.0)),
        objects=(
            SceneObject(
                shape="sphere", scale=(2.0, 2.0, 2.0), material=Material(model="mirror", kr="gold")
            ),
        ),
        render=RenderSettings(width=48, height=36, reflections="traced", bounces=16),
    )
    p = prepare(inside)
    assert p.traced.traced == (0,)  # seen from inside, a closed sphere sees itself
    with Renderer(inside, context=ctx, float_output=True) as r:
        img = r.render()[..., :3]
    assert np.isfinite(img).all() and img.min() >= 0
    # every pixel shows the inside; gold loses light at each bounce: dark, not black
    assert 0 < img.mean() < 1.0
    # a camera skimming the knot's surface: rays at grazing angles
    sc = traced(small_default(64, 48), bounces=4, trace_samples=4)
    graze = replace(sc, camera=Camera(eye=(1.05, 0.62 * 0.35, 1.2), target=(1.05, 0.0, -3.0)))
    with Renderer(graze, context=ctx, float_output=True) as r:
        img = r.render()
    assert np.isfinite(img).all() and img.min() >= 0


@pytest.mark.parametrize("spheres", ["mesh", "analytic"])
@pytest.mark.parametrize("bounces", [1, 3])
def test_inside_a_gold_mirror_in_a_white_sky_every_pixel_is_gold_to_the_bounces(
    ctx, tmp_path, spheres, bounces
):
    """The eye inside a closed gold mirror sphere: it was not drawn at all (its faces
    culled from inside, the analytic ray's hit behind the eye), so the picture was the
    bare sky, which `0 < mean < 1` let through. In a uniform white sky every pixel's path
    meets the inside bounces + 1 times and leaves with Kr^(bounces + 1); with maps, one
    reflection: Kr. The bare sky would be 1."""
    from vkenv.images import write_float
    from vkenv.materials import KR_PRESETS

    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        write_float(tmp_path / f"{name}.exr", np.full((8, 8, 3), 1.0, np.float32))
    gold = np.array(KR_PRESETS["gold"])
    scene = Scene(
        camera=Camera(eye=(0.1, -0.05, 0.3), target=(0.4, 0.2, -1.0), fov_y=80.0),
        environment=Environment(source=str(tmp_path / "{face}.exr")),
        objects=(SceneObject(shape="sphere", material=Material(model="mirror", kr="gold")),),
        render=RenderSettings(
            width=40, height=30, samples=1, spheres=spheres, reflections="traced", bounces=bounces
        ),
    )
    for how, want in (("traced", gold ** (bounces + 1)), ("maps", gold)):
        sc = replace(
            scene,
            render=replace(
                scene.render, reflections=how, bounces=bounces if how == "traced" else 0
            ),
        )
        with Renderer(sc, context=ctx, float_output=True) as r:
            img = r.render()[..., :3]
        # half-float cube texels: 1e-3
        assert np.abs(img - want).max() < 2e-3, (how, spheres, img.reshape(-1, 3).min(0), want)


@pytest.mark.slow
@pytest.mark.parametrize("paths", [1, 4])
def test_accumulated_noise_falls_as_one_over_the_root_of_the_samples(ctx, paths):
    """Passes of ``paths`` paths a pixel each: 4x the passes, half the noise. (A pass
    numbered as if it held one path still passes this at 4 paths: its overlapping
    samples and each pass's own jitter keep the noise falling nearly as fast; the chunk
    test below is the one that catches it.)"""
    sc = traced(small_default(64, 48), bounces=1, trace_samples=paths)
    with Renderer(replace(sc, render=replace(sc.render, trace_samples=64, accumulate=16)),
                  context=ctx, float_output=True) as r:  # fmt: skip
        truth = r.render()[..., :3]
        shown = r.aovs(("object",))["object"]
    knot = interior(np.where(shown == 1, 1, -1))
    rms = []
    for acc in (1, 4, 16):
        with Renderer(replace(sc, render=replace(sc.render, accumulate=acc)), context=ctx,
                      float_output=True) as r:  # fmt: skip
            img = r.render()[..., :3]
        rms.append(float(np.sqrt(((img - truth)[knot] ** 2).mean())))
    # 4x the samples: half the noise (the reference's own noise is 1/32 of one sample's);
    # passes of 4 paths are numbered consecutively from one low-discrepancy sequence, whose
    # error falls a little faster (2.6x measured from 16 to 64 paths)
    for a, b in itertools.pairwise(rms):
        assert 1.6 < a / b < (2.5 if paths == 1 else 3.2), rms


def test_the_passes_jitter_covers_the_pixel_with_uncorrelated_axes():
    """The accumulated passes sample the pixel at Halton (2, 3) points: over 64 passes
    the two axes are uncorrelated and every quarter-by-quarter cell of the pixel holds
    3 to 5 of them (one base for both axes would put every point on the diagonal)."""
    from vkenv.uniforms import pass_jitter

    p = np.array([pass_jitter(k) for k in range(64)])
    assert np.all(np.abs(p) <= 0.5) and len({tuple(q) for q in p}) == 64
    assert abs(np.corrcoef(p[:, 0], p[:, 1])[0, 1]) < 0.1
    cells, _, _ = np.histogram2d(p[:, 0], p[:, 1], bins=4, range=[[-0.5, 0.5]] * 2)
    assert cells.min() >= 3 and cells.max() <= 5, cells


def test_accumulated_edges_cover_as_supersampled_ones(ctx):
    """The silhouettes of 64 accumulated passes against 8x8 supersampling: each edge
    pixel's coverage (alpha) is the share of the pixel's area inside, both ways, within
    a few sixty-fourths (the two sample patterns differ)."""
    sc = traced(small_default(64, 48, mirrors=True), bounces=1)
    sc = replace(sc, environment=replace(sc.environment, background=False))
    covered = []
    for render in ({"accumulate": 64}, {"supersample": 8}):
        with Renderer(replace(sc, render=replace(sc.render, **render)), context=ctx,
                      float_output=True) as r:  # fmt: skip
            covered.append(r.render()[..., 3])
    acc, ss = covered
    edge = ((ss > 0.02) & (ss < 0.98)) | ((acc > 0.02) & (acc < 0.98))
    assert edge.sum() > 60
    d = np.abs(acc - ss)[edge]
    assert d.mean() < 0.04 and d.max() < 0.2, (d.mean(), d.max())


def test_paths_drawn_in_chunks_are_the_same_samples_as_in_one_pass(ctx, monkeypatch):
    """A traced picture too heavy for one submission draws its paths in chunks (so that
    Ctrl-C is answered between them): chunk j of k numbers its samples on from chunk j-1,
    so the picture is the one pass's, to float rounding. Had the chunks drawn the same
    samples (or overlapping ones), their mean would be a picture of fewer paths."""
    from vkenv import budget

    sc = traced(small_default(48, 36), bounces=1, trace_samples=16)
    one = prepare(sc, float_output=True)
    assert one.trace_chunks == 1
    r = sc.render
    pixels = r.width * r.height * r.supersample**2
    coverage = 2 if r.samples > 1 else 1
    # room for 4 paths a pixel in a submission, each with its shadow ray: 4 chunks of 4
    monkeypatch.setattr(budget, "SUBMIT_WORK", pixels * budget.RAY_WORK * coverage * 4 * 2)
    four = prepare(sc, float_output=True)
    assert four.trace_chunks == 4
    pictures = []
    for p in (one, four):
        with Renderer(sc, context=ctx, float_output=True, prepared=p) as r:
            pictures.append(r.render()[..., :3])
    a, b = pictures
    assert np.abs(a - b).max() <= 1e-5 * max(1.0, float(a.max())), np.abs(a - b).max()


def test_without_ray_queries_auto_takes_the_bvh(monkeypatch):
    """VKENV_RAY_QUERY=0 hides ray queries (as on lavapipe 22.3 and many GPUs): auto then
    walks the BVH, and the picture is the ray queries' within their agreement."""
    from vkenv.gpu import Context

    sc = traced(small_default(), bounces=2)
    monkeypatch.setenv("VKENV_RAY_QUERY", "0")
    with Context(validation=True) as own:
        assert not own.info.ray_query
        with Renderer(sc, context=own, float_output=True) as r:
            assert r.info.traversal == "bvh"
            bvh = r.render()[..., :3]
        assert not own.messages, own.messages
    monkeypatch.delenv("VKENV_RAY_QUERY")
    with Context(validation=True) as own:
        if not own.info.ray_query:
            pytest.skip("the device has no ray queries (VK_KHR_ray_query)")
        with Renderer(sc, context=own, float_output=True) as r:
            assert r.info.traversal == "ray-query"
            rq = r.render()[..., :3]
        assert not own.messages, own.messages
    assert np.abs(bvh - rq).mean() < 1e-3


def test_new_materials_trace_with_the_new_records(ctx):
    """set_materials on a traced scene: the hit objects' records (Kr, roughness) are the
    new ones, as a renderer made for them draws."""
    sc = traced(small_default(), bounces=2)
    objs = sc.objects
    copper = (objs[0], replace(objs[1], material=Material(model="mirror", kr="copper")))
    with Renderer(sc, context=ctx) as r:
        r.set_materials([o.material for o in copper])
        changed = r.render()
    with Renderer(replace(sc, objects=copper), context=ctx) as r:
        fresh = r.render()
    assert np.array_equal(changed, fresh)


@pytest.mark.parametrize("roughness", [0.3, 0.6])
def test_a_traced_rough_lobe_is_the_full_ggx_brdf(ctx, roughness):
    """A rough sphere (a speck far behind the camera makes it trace) against the full
    GGX BRDF integrator (Smith shadowing, Fresnel 1: shaders/glsl/reference_brdf.comp):
    the mean agrees within 0.5% (measured 0.01-0.03%); the pixels differ by the noise."""
    from vkenv import scene_from_dict
    from vkenv.accuracy.measure import view_rays
    from vkenv.gpu.reference import BrdfIntegrator

    sc = scene_from_dict(
        {
            "camera": {"eye": [0, 0.3, 3.2], "target": [0, 0, 0], "fov_y": 45},
            "environment": {"source": "sky", "size": 64},
            "render": {"width": 48, "height": 48, "samples": 1, "reflections": "traced",
                       "bounces": 1, "trace_samples": 32, "accumulate": 4},
            "objects": [
                {"shape": "sphere", "material": {"model": "prefiltered", "roughness": roughness}},
                {"shape": "sphere", "position": [0, 0, 40], "scale": 0.01},
            ],
        }
    )  # fmt: skip
    with Renderer(replace(sc, render=replace(sc.render, accumulate=1)), context=ctx,
                  float_output=True) as r:  # fmt: skip
        a = r.aovs(("normal", "object"))  # AOVs at the pixel centres: no jitter
    shown = a["object"] == 0
    inner = inside(shown)
    with Renderer(sc, context=ctx, float_output=True) as r:
        img = r.render()[..., :3]
        brdf = BrdfIntegrator(ctx, r.cube)
        try:
            n = np.where(shown[..., None], a["normal"], 0).reshape(-1, 3)
            ref = brdf.integrate(n, -view_rays(sc).reshape(-1, 3), roughness, 2048)
        finally:
            brdf.destroy()
    ref = ref.reshape(img.shape)
    bias = (img - ref)[inner].sum() / ref[inner].sum()
    assert abs(bias) < 0.005, bias


def test_auto_leaves_a_cpu_devices_ray_queries_for_the_bvh_in_a_big_scene(ctx, tmp_path):
    """render.traversal = auto: ray queries below `CPU_RAY_QUERY_TRIANGLES` triangles
    rays can hit on a CPU device, the BVH from there; a GPU keeps its ray queries; a
    device without them takes the BVH."""
    from vkenv.passes.trace import CPU_RAY_QUERY_TRIANGLES as MOST
    from vkenv.passes.trace import traversal

    assert traversal("auto", True, MOST - 1, cpu=True) == "ray-query"
    assert traversal("auto", True, MOST, cpu=True) == "bvh"
    assert traversal("auto", True, 10 * MOST, cpu=False) == "ray-query"
    assert traversal("auto", False, 0, cpu=False) == "bvh"
    assert traversal("bvh", True, 0, cpu=False) == "bvh"
    needs_ray_query(ctx)
    assert ctx.info.type == "CPU"
    path = geometry.write_obj(geometry.torus_knot(segments=1100, sides=32), tmp_path / "k.obj")
    sc = default_scene()
    objs = (sc.objects[0], replace(sc.objects[1], shape="mesh", mesh=str(path)))
    render = replace(sc.render, width=32, height=24, samples=1, reflections="traced", bounces=1)
    with Renderer(replace(sc, objects=objs, render=render), context=ctx) as r:
        rays = r._frame.res.peek("scene-rays")
        assert rays.triangles >= MOST and rays.traversal == "bvh"
    with Renderer(replace(sc, render=render), context=ctx) as r:
        assert r._frame.res.peek("scene-rays").triangles == 40704  # the sphere's and knot's
        assert r._frame.res.peek("scene-rays").traversal == "bvh"
    knot = replace(sc, objects=(replace(sc.objects[0], shape="knot"),), render=render)
    with Renderer(knot, context=ctx) as r:
        rays = r._frame.res.peek("scene-rays")
        assert rays.triangles < MOST and rays.traversal == "ray-query"
