"""What a scene needs: the resources and passes that render it as well as everything-on, each
with the reason it is there (or is left out) and its memory.

Pure: the plan is made by `vkenv.prepare.prepare` from the scene, its prepared environment
and meshes, before any GPU work, and `vkenv.Renderer` allocates exactly what it lists: the
bytes here come from the same fields and the same function (`vkenv.formats.image_bytes`)
that the GPU layer's images report, so the plan cannot disagree with the allocation.
``everything=True`` gives the plan with nothing left out, for comparison.

The plan decides (sizes, levels, formats, depth, which objects get dynamic maps, the
prefiltered levels); its items and the frame's passes are the passes' own
(`vkenv.passes`): `plan_passes` asks each pass what it costs and keeps those the scene
needs, in the order their declared uses allow, less those whose outputs nothing reads
(culled: their items are listed, absent, with why).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from . import envlight, lights
from .envdata import HostEnvironment
from .formats import fmt, level_size, mip_levels, target_format
from .ggx import PrefilterLayout, prefilter_layout
from .passes.base import cull, order
from .probing import probe_box, probe_box_rule, probe_prefilter
from .records import Item, Plan, PlannedPass
from .scene import Scene

if TYPE_CHECKING:
    from .records import Prepared

CONVEX_SHAPES = ("sphere", "cube")


def footprint_size(scene: Scene) -> int:
    """The face size whose texels are as small as the image's pixels: a finer cube cannot be
    seen. A face spans 90 degrees; a pixel fov_y / height. Flat mirrors show the
    environment at the pixels' own angle; curved mirrors (convex or not) shrink it, so they
    never need more."""
    pixel = math.radians(scene.camera.fov_y) / scene.render.height
    return max(1, math.ceil((math.pi / 2) / pixel))


def environment_size(
    scene: Scene, equirect: tuple[int, bool] | None
) -> tuple[int, tuple[str, ...]]:
    """The face size the environment's cube is made at, and a one-line note when the
    backdrop is shown magnified though the source holds more. ``equirect``: (width, HDR)
    of an equirect source (`vkenv.environment.equirect_header`), else None.

    ``environment.size`` when given. Else a procedural sky's shipped size (its faces are
    smooth), and for an equirect what the picture resolves (`footprint_size`), at least
    the 256 every source had before, at most the source's own detail (a face spans a
    quarter of the equator: width / 4 texels) and halved until the memory budget holds
    it. Faces, crosses, strips and KTX2 files keep their own size whatever this says."""
    from . import budget
    from .environment.skies import SHIPPED_SIZE
    from .scene import MAX_CUBE_SIZE

    env, need = scene.environment, footprint_size(scene)
    size, why = env.size, "environment.size"
    if equirect is None:
        return size or SHIPPED_SIZE, ()
    width, hdr = equirect
    detail = max(1, width // 4)
    if size is None:
        size, why = min(max(need, SHIPPED_SIZE), max(detail, SHIPPED_SIZE), MAX_CUBE_SIZE), ""
        while size > SHIPPED_SIZE and not budget.fits(
            budget.environment_image_bytes(width, width // 2, size, hdr)
        ):
            size, why = max(SHIPPED_SIZE, size // 2), "the memory budget"
    shown = min(need, detail)
    if not env.background or not why or 2 * size > shown:
        return size, ()
    name = env.source if isinstance(env.source, str) else "the source"
    return size, (
        f"environment: the backdrop is magnified {need / size:.1f}x: the picture resolves "
        f"{need}² texels a face and {name} holds {detail}², but the cube is {size}² ({why}); "
        f"--env-size {shown} would show it",
    )


def needed_levels(scene: Scene, size: int) -> tuple[int, str]:
    """How many levels of a cube of ``size`` the materials and the skybox can read."""
    full = mip_levels(size)
    reasons, need, footprint = [], 1, scene.environment.background
    for i, o in enumerate(scene.objects):
        curved = o.shape != "cube"
        reach = o.material.spec.reach(o.material, curved, full)
        if reach.why:
            reasons.append(f"objects[{i}] {reach.why}")
        need = max(need, reach.levels)
        footprint = footprint or (o.material.spec.footprint and not curved)
    if footprint:
        # The skybox and flat mirrors minify the cube by the pixel's angle over a texel's.
        lod = math.log2(max(1.0, size / footprint_size(scene)))
        need = max(need, min(full, math.ceil(lod) + 2))  # +1 trilinear's upper level, +1 margin
        reasons.append(f"the skybox's footprint reaches level {math.ceil(lod)}")
    return need, "; ".join(reasons) or "no material reads a blurred level"


def _cube_size(scene: Scene, env: HostEnvironment, everything: bool) -> tuple[int, list[Item]]:
    """The face size to keep: halved while the screen cannot show the finer level."""
    size, fit = env.size, footprint_size(scene)
    if everything or env.equirect or env.size <= 2 * fit:
        return size, []
    while size > 2 * fit and size % 2 == 0:
        size //= 2
    why = (
        f"the image's pixels span {90 / fit:.3f} degrees, a {env.size}² face's texels "
        f"{90 / env.size:.3f}: the top levels down to {size}² cannot be seen "
        "(override: --everything)"
    )
    return size, [Item("smaller cube", True, why)]


def _depth(scene: Scene, everything: bool) -> tuple[bool, str]:
    """A depth buffer, unless there is no object, or one convex object alone cannot hide
    anything and no skybox is drawn: with a skybox the depth test keeps the sky, drawn
    after the objects, off their pixels (without it the sky went first and the object's
    pixels were shaded twice; docs/plan.md has what each costs)."""
    objs = scene.objects
    convex_alone = len(objs) <= 1 and all(o.shape in CONVEX_SHAPES for o in objs)
    if everything:
        return True, "everything on"
    if not objs:
        return False, "no object: the skybox or the clear colour is every pixel"
    if not convex_alone:
        return True, "objects can hide each other or themselves"
    if scene.environment.background:
        return True, "the skybox is drawn after the object, only where the object is not"
    return False, "one convex object, back faces culled, no skybox: nothing can hide anything"


def _prefilter(scene: Scene, levels: int, everything: bool) -> tuple[bool, PrefilterLayout]:
    """Whether the GGX-prefiltered map exists, and the levels it holds: those its
    materials read (all, everything on)."""
    readers = [o for o in scene.objects if o.material.spec.prefiltered]
    layout = prefilter_layout(
        [] if everything else [r for o in readers for r in o.read_roughness()],
        keep_level0=scene.environment.prefilter == "sun",
        chain=levels,
    )
    return bool(readers) or everything, layout


def _light_rows(scene: Scene, env: HostEnvironment, size: int, prefiltered: bool) -> int:
    """Rows the light list is allocated with: every texel a bright source could be when
    the prefiltered map splits the sun off (float sources only), else none."""
    split = prefiltered and scene.environment.prefilter == "sun" and fmt(env.format).float
    return lights.capacity(size) if split else 0


def _light_table(sampled: bool, size: int, levels: int, why: str) -> tuple[int, int, str]:
    """The face size of the environment light's table (0: none, where traced paths do
    not draw by the light), and the cube's levels and their reason with the level it is
    made of."""
    if not sampled:
        return 0, levels, why
    level = envlight.table_level(size)
    if levels <= level:
        levels, why = level + 1, f"{why}; the traced light's table is made of level {level}"
    return level_size(size, level), levels, why


def make_plan(
    scene: Scene,
    env: HostEnvironment,
    objects: Sequence[Any],
    meshes: Any,
    probes: tuple[tuple[int, ...], str],
    *,
    float_output: bool,
    everything: bool = False,
    averaged: int = 1,
    light_sampled: bool = False,
) -> Plan:
    """The plan's decisions for ``scene`` with its prepared environment, objects
    (`vkenv.prepare.PreparedObject`), meshes and the objects that get dynamic maps
    (`vkenv.probing.probed_objects`); `plan_passes` adds the items and passes.
    ``averaged``: the passes a picture is averaged over (render.accumulate times the
    traced paths' chunks: `vkenv.trace.trace_chunks`), which make its target float.
    ``light_sampled``: traced paths draw directions by the environment's light
    (`vkenv.trace.light_sampled`), from a table made of a level of the cube."""
    size, size_items = _cube_size(scene, env, everything)
    levels, why_levels = mip_levels(size), "everything on: the full chain"
    if not everything:
        levels, why_levels = needed_levels(scene, size)
    light_table, levels, why_levels = _light_table(light_sampled, size, levels, why_levels)
    prefiltered, layout = _prefilter(scene, levels, everything)
    depth, why_depth = _depth(scene, everything)
    target = target_format(
        float_output=float_output,
        lecture=scene.render.color == "lecture",
        supersample=scene.render.supersample,
        accumulate=averaged,
    )
    picked, why_probes = probes
    return Plan(
        cube_size=size,
        cube_levels=levels,
        source_size=env.size,
        cube_format=env.format,
        target_format=target,
        depth=depth,
        skybox=scene.environment.background,
        prefiltered=prefiltered,
        prefilter=layout,
        samples=scene.render.samples,
        why_levels=why_levels,
        why_depth=why_depth,
        size_items=tuple(size_items),
        probes=picked,
        rounds=scene.render.bounces if picked else 0,
        why_probes=why_probes,
        probe_layouts=tuple(probe_prefilter(scene, i) for i in picked),
        probe_box=probe_box(scene, objects, meshes) if picked else None,
        probe_box_rule=probe_box_rule(scene),
        light_rows=_light_rows(scene, env, size, prefiltered),
        light_table=light_table,
    )


def plan_passes(prepared: Prepared) -> Plan:
    """The plan of ``prepared`` with every pass's items and the kept passes in the order
    their reads and writes allow: the one description of the frame."""
    ordered = order(list(prepared.passes), prepared)
    kept, culled = cull([p for p in ordered if p.kept(prepared)], prepared)
    items = tuple(
        i if p not in culled else _culled(i) for p in prepared.passes for i in p.items(prepared)
    )
    # a read of what no kept pass writes is no dependency (the objects' set binds the
    # environment where there is no prefiltered map): the plan lists the ones there are
    written = {w for p in kept for w in p.writes(prepared)}
    passes = tuple(
        PlannedPass(
            p.name,
            p.stage,
            tuple(r for r in p.reads(prepared) if r in written),
            p.writes(prepared),
            tuple(
                f"{a.resource} ({a.use})"
                for a in p.uses(prepared)
                if a.writes or a.resource in written
            ),
        )
        for p in kept
    )
    return replace(prepared.plan, items=items, passes=passes, order=tuple(p.name for p in ordered))


def _culled(item: Item) -> Item:
    """An item of a pass the scene keeps whose outputs nothing reads (`cull`)."""
    why = f"culled: nothing the frame keeps reads what its pass writes ({item.why})"
    return replace(item, present=False, why=why, bytes=0)


def format_plan(plan: Plan) -> str:
    lines = []
    for it in plan.items:
        mark = "+" if it.present else "-"
        mem = f"{it.bytes / 2**20:9.2f} MiB" if it.bytes else " " * 13
        when = " (while building)" if it.transient else ""
        lines.append(f"{mark} {it.name:56s} {mem}  {it.why}{when}")
    lines.append(f"  {'total device memory held':56s} {plan.memory / 2**20:9.2f} MiB")
    lines.append(
        "  passes (in order; once: when the renderer is made, frame: every frame), each "
        "resource with its use:"
    )
    for p in plan.passes:
        when = "once " if p.stage == "build" else "frame"
        lines.append(f"    {when} {p.name:20s} {', '.join(p.uses)}")
    return "\n".join(lines)
