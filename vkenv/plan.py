"""What a scene needs: the resources and passes that render it as well as everything-on, each
with the reason it is there (or is left out) and its memory.

Pure: the plan is made by `vkenv.prepare.prepare` from the scene, its prepared environment
and meshes, before any GPU work, and `vkenv.Renderer` allocates exactly what it lists: the
bytes here come from the same fields and the same function (`vkenv.formats.image_bytes`)
that the GPU layer's images report, so the plan cannot disagree with the allocation.
``everything=True`` gives the plan with nothing left out, for comparison.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import lights
from .envdata import HostEnvironment
from .formats import (
    DEPTH_FORMAT,
    PREFILTERED_FORMAT,
    PROBE_FORMAT,
    cube_bytes,
    image_bytes,
    mip_levels,
    target_format,
)
from .geometry import Mesh
from .ggx import PrefilterLayout, SunSplit, prefilter_layout
from .scene import Scene

CONVEX_SHAPES = ("sphere", "cube")
# The Frame uniform block (shaders/glsl/frame.glsl): six mat4 and a vec4.
FRAME_BYTES = 6 * 64 + 16
CAPTURE_BYTES = 4 * 16  # frame.glsl's Capture block: where a set's maps were captured


@dataclass(frozen=True)
class Item:
    """One resource or pass: present or left out, why, and its device memory in bytes.
    A ``transient`` item exists only while the renderer is built."""

    name: str
    present: bool
    why: str
    bytes: int = 0
    transient: bool = False
    group: str = ""


@dataclass(frozen=True)
class Plan:
    cube_size: int  # face size of the cube as sampled
    cube_levels: int  # mip levels allocated and generated
    source_size: int  # face size of the environment as given
    cube_format: str
    target_format: str
    depth: bool
    skybox: bool
    prefiltered: bool
    prefilter: PrefilterLayout  # the levels of the prefiltered map that are made
    samples: int
    # The render pass's draws in order: with no depth buffer the background goes first
    # and the one convex object over it; with depth the skybox is drawn last, depth-tested
    # against the cleared far plane, so it shades only the pixels no object covers.
    draw_order: tuple[str, ...] = ("objects", "skybox")
    items: tuple[Item, ...] = field(default=())
    # Objects (their indices) that read a dynamic cube map rendered from their centre,
    # and the rounds rendered (render.bounces); none when no object can see another.
    probes: tuple[int, ...] = ()
    rounds: int = 0

    @property
    def base_level(self) -> int:
        """Levels of the source's chain skipped because the screen cannot show them."""
        return int(math.log2(self.source_size // self.cube_size)) if self.cube_size else 0

    @property
    def target_bytes(self) -> int:
        """Bytes of the render target's images and readback buffer."""
        return sum(i.bytes for i in self.items if i.present and i.group == "target")

    @property
    def memory(self) -> int:
        """Device memory held once built (texel and buffer bytes, before driver padding)."""
        return sum(i.bytes for i in self.items if i.present and not i.transient)


def footprint_size(scene: Scene) -> int:
    """The face size whose texels are as small as the image's pixels: a finer cube cannot be
    seen. A face spans 90 degrees; a pixel fov_y / height. Flat mirrors show the
    environment at the pixels' own angle; curved mirrors (convex or not) shrink it, so they
    never need more."""
    pixel = math.radians(scene.camera.fov_y) / scene.render.height
    return max(1, math.ceil((math.pi / 2) / pixel))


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


def _environment_items(
    scene: Scene, env: HostEnvironment, size: int, levels: int, base: int, why: str
) -> list[Item]:
    fmt = env.format
    items = [
        Item(
            f"cube {size}² {fmt}, {levels} of {mip_levels(size)} levels",
            True,
            why,
            cube_bytes(size, fmt, levels),
        )
    ]
    upload = "equirect image" if env.equirect else f"{env.size}² faces"
    if env.equirect:
        h, w = env.data.image.shape[:2]
        items.append(
            Item(
                "equirect image (upload)",
                True,
                "converted to faces on the GPU",
                image_bytes(w, h, env.input_format),
                transient=True,
            )
        )
    items.append(
        Item(
            f"staging buffer ({upload})",
            True,
            "host data copied to the device",
            env.data.image.nbytes if env.equirect else env.data.faces.nbytes,
            transient=True,
        )
    )
    if base:
        items.append(
            Item(
                f"full {env.size}² chain before levels 0..{base - 1} are dropped",
                True,
                "the mip chain is made from the source's own level 0",
                cube_bytes(env.size, fmt, levels + base),
                transient=True,
            )
        )
    items.append(
        Item(
            "equirect conversion (compute)",
            env.equirect,
            "the source is an equirect image" if env.equirect else "the source is six faces",
        )
    )
    return items


def _target_items(scene: Scene, target: str, depth: bool, why_depth: str) -> list[Item]:
    r = scene.render
    k = r.supersample
    w, h, s = r.width * k, r.height * k, r.samples
    return [
        Item(
            "depth buffer",
            depth,
            why_depth,
            image_bytes(w, h, DEPTH_FORMAT, samples=s) if depth else 0,
            group="target",
        ),
        Item(
            f"multisampled colour x{s}",
            s > 1,
            "asked for (render.samples)" if s > 1 else "not asked for",
            image_bytes(w, h, target, samples=s) if s > 1 else 0,
            group="target",
        ),
        Item(
            f"colour target {w}x{h} ({target})",
            True,
            f"{k}x{k} samples a pixel, averaged on the host in linear light"
            if k > 1
            else "float output asked for (.exr, .npy)"
            if target == "rgba32f"
            else "PNG output: 8-bit after tone mapping",
            image_bytes(w, h, target),
            group="target",
        ),
        Item(
            "readback buffer",
            True,
            "the finished image, read by the host",
            image_bytes(w, h, target),
            group="target",
        ),
        Item("frame uniforms", True, "camera matrices and exposure", FRAME_BYTES),
        Item(
            "environment capture block",
            True,
            "its box and capture point (zeros: distant), its prefiltered levels",
            CAPTURE_BYTES,
        ),
    ]


def _mesh_items(meshes: Mapping[tuple, Mesh]) -> list[Item]:
    items = []
    for mesh in meshes.values():
        v, i = len(mesh.positions) * 24, mesh.indices.nbytes
        items.append(
            Item(
                f"mesh {mesh.name}: vertices and indices",
                True,
                f"{len(mesh.positions)} vertices, {len(mesh.indices)} triangles",
                v + i,
            )
        )
        items.append(
            Item(
                f"staging buffers ({mesh.name})",
                True,
                "host data copied over",
                max(v, i),
                transient=True,
            )
        )
    return items


def _prefilter_item(
    scene: Scene, size: int, levels: int, everything: bool
) -> tuple[bool, PrefilterLayout, Item]:
    """Whether the GGX-prefiltered map exists, the levels it holds, and its item."""
    readers = [o.material for o in scene.objects if o.material.spec.prefiltered]
    prefiltered = bool(readers) or everything
    split = scene.environment.prefilter == "sun"
    layout = prefilter_layout(
        [] if everything else [m.roughness for m in readers], keep_level0=split, chain=levels
    )
    why = (
        "a prefiltered material reads it"
        if readers
        else ("everything on" if everything else "no material reads it")
    )
    if prefiltered and layout.stored < layout.levels:
        why += (
            f"; the materials read levels {layout.first}..{layout.last} of "
            f"{layout.levels}, the rest are never made"
        )
    face = max(1, size >> layout.first)
    item = Item(
        f"GGX-prefiltered cube {face}² {PREFILTERED_FORMAT}, {layout.stored} levels (compute)",
        prefiltered,
        why,
        cube_bytes(face, PREFILTERED_FORMAT, layout.stored) if prefiltered else 0,
    )
    return prefiltered, layout, item


def lights_rows(scene: Scene, env: HostEnvironment, size: int, prefiltered: bool) -> int:
    """Rows the light list is allocated with: every texel a bright source could be when
    the prefiltered map splits the sun off (float sources only), else none."""
    from .formats import fmt

    split = prefiltered and scene.environment.prefilter == "sun" and fmt(env.format).float
    return lights.capacity(size) if split else 0


def _lights_item(scene: Scene, env: HostEnvironment, size: int, prefiltered: bool) -> Item:
    rows = lights_rows(scene, env, size, prefiltered)
    if not rows:
        why = "the header only: no bright source is split off"
    else:
        from .ggx import SOURCE_SR, SPLIT_SOURCES

        why = (
            "bright texels evaluated per pixel (environment.prefilter = sun): the compact "
            f"sources (at most {SPLIT_SOURCES}, each within {SOURCE_SR} sr), up to {rows} "
            "texels; larger bright areas stay in the prefiltered map"
        )
        counted = _split_of(env, size)
        if counted is not None:
            about = "about " if env.equirect else ""
            why += f"; here {about}{counted.describe()}"
    return Item("light list (storage buffer)", True, why, lights.buffer_bytes(rows))


def _split_of(env: HostEnvironment, size: int) -> SunSplit | None:
    """What `vkenv.ggx.split_sun` makes of the environment, up to 512² faces (the split of
    a 1024² cube takes seconds, which the plan would add to every renderer's start): of
    its faces where they are on the host at the cube's size; of an equirect's conversion
    on the CPU (the GPU's differs in the last bits, so texels at the threshold may
    differ); else None."""
    from .envdata import CubeFaces, Equirect, equirect_faces
    from .ggx import split_sun

    data = env.data
    if size > 512:
        return None
    for held, held_size, held_format, split in _SPLITS:  # set_materials plans again
        if held() is data and (held_size, held_format) == (size, env.format):
            return split
    if isinstance(data, Equirect):
        data = equirect_faces(data, size)
    if not isinstance(data, CubeFaces) or data.size != size:
        return None
    faces = np.asarray(data.faces, np.float32)
    if env.format == "rgba16f":  # the split is of what the GPU reads back
        faces = faces.astype(np.float16).astype(np.float32)
    split = split_sun(faces)[1]
    _SPLITS[:] = [(weakref.ref(env.data), size, env.format, split), *_SPLITS[:3]]
    return split


# The last few environments' splits (by the identity of their host data, held weakly), so
# that a plan made again for new materials does not split the same faces again.
_SPLITS: list[tuple[Any, int, str, SunSplit]] = []


def _depth(scene: Scene, everything: bool) -> tuple[bool, str]:
    """A depth buffer, unless one convex object alone cannot hide anything and no skybox
    is drawn: with a skybox the depth test keeps the sky, drawn after the objects, off
    their pixels (without it the sky went first and the object's pixels were shaded
    twice; docs/plan.md has what each costs)."""
    objs = scene.objects
    convex_alone = len(objs) <= 1 and all(o.shape in CONVEX_SHAPES for o in objs)
    if everything:
        return True, "everything on"
    if not convex_alone:
        return True, "objects can hide each other or themselves"
    if scene.environment.background:
        return True, "the skybox is drawn after the object, only where the object is not"
    return False, "one convex object, back faces culled, no skybox: nothing can hide anything"


def _pass_items(scene: Scene) -> list[Item]:
    bg = scene.environment.background
    models = sorted({o.material.model for o in scene.objects})
    return [
        Item(
            "skybox pass",
            bg,
            "the background is visible" if bg else "environment.background = false",
        ),
        Item(
            f"pipelines: {', '.join(models) or 'none'}",
            bool(models),
            "one variant per material model present (specialization constants)",
        ),
        _spheres_item(scene),
    ]


def _spheres_item(scene: Scene) -> Item:
    spheres = sum(o.shape == "sphere" for o in scene.objects)
    if scene.render.spheres == "analytic":
        return Item(
            f"analytic spheres ({spheres})",
            spheres > 0,
            "render.spheres = analytic: ray-cast in a hull around each, no tessellation"
            if spheres
            else "render.spheres = analytic, but the scene has no sphere",
        )
    return Item(
        "analytic spheres",
        False,
        "render.spheres = mesh: spheres are tessellated (the lecture's)"
        if spheres
        else "no sphere in the scene",
    )


def probed_objects(scene: Scene) -> tuple[tuple[int, ...], str]:
    """The objects that get a dynamic cube map, and why (or why none)."""
    objs = scene.objects
    if scene.render.bounces == 0:
        return (), "render.bounces = 0: every object reads the environment (the lecture's)"
    if len(objs) < 2:
        return (), "no object can see another (one object)"
    if scene.render.color == "lecture":
        return (), "render.color = lecture: its UNORM mode reads the environment only"
    picked = tuple(i for i, o in enumerate(objs) if o.material.spec.probes)
    if not picked:
        return (), "no object's material reads a cube map"
    return picked, f"{len(objs)} objects see each other; {scene.render.bounces} round(s)"


def probe_box_kind(scene: Scene) -> str | None:
    """The box the dynamic cube maps are read in: "given" (render.probe_box_min/max),
    "bounds" (the box holding every object), "environment" (auto, where the environment
    has one), or None: read as distant. `vkenv.prepare.probe_box` computes its corners."""
    r = scene.render
    if r.probe_box_min is not None:
        return "given"
    if r.probe_box == "bounds":
        return "bounds"
    if r.probe_box == "auto" and scene.environment.box is not None:
        return "environment"
    return None


def probe_box_rule(scene: Scene) -> str:
    """How the dynamic cube maps are read, in words (the plan's item)."""
    kind, r = probe_box_kind(scene), scene.render
    if kind == "given":
        return f"box projected in the given box {list(r.probe_box_min)} .. {list(r.probe_box_max)}"
    if kind == "bounds":
        return "box projected in the box holding every object"
    if kind == "environment":
        return "box projected in the environment's box"
    return "read as distant"


def box_projected(scene: Scene) -> bool:
    """Whether any lookup of the scene is box-projected (the environment has a box, or
    its dynamic maps are read in one): shaders compile box_project in only then."""
    if scene.environment.box is not None:
        return True
    return bool(probed_objects(scene)[0]) and probe_box_kind(scene) is not None


def probe_sets(rounds: int) -> int:
    """Cube maps a probe needs: one, or two taking turns (each round reads the last)."""
    return 1 if rounds <= 1 else 2


def probe_prefilter(scene: Scene, i: int) -> PrefilterLayout | None:
    """The prefiltered levels object ``i``'s dynamic map needs: the levels its material
    reads of a cube of probe_size (None: its material reads the map itself)."""
    m = scene.objects[i].material
    if not m.spec.prefiltered:
        return None
    return prefilter_layout([m.roughness], chain=mip_levels(scene.render.probe_size))


def _probe_items(scene: Scene, probes: tuple[int, ...], why: str) -> list[Item]:
    if not probes:
        return [Item("dynamic cube maps", False, why)]
    n, rounds = scene.render.probe_size, scene.render.bounces
    sets = probe_sets(rounds)
    twice = " x2" if sets > 1 else ""
    items = []
    for i in probes:
        items.append(
            Item(
                f"dynamic cube map {n}² {PROBE_FORMAT} of object {i} ({scene.objects[i].shape})"
                + twice,
                True,
                why + (": two maps take turns" if sets > 1 else ""),
                sets * cube_bytes(n, PROBE_FORMAT),
            )
        )
        layout = probe_prefilter(scene, i)
        if layout is not None:
            face = max(1, n >> layout.first)
            items.append(
                Item(
                    f"its GGX-prefiltered levels {face}² {PREFILTERED_FORMAT}, "
                    f"{layout.stored} levels{twice}",
                    True,
                    f"a prefiltered material: remade from the map every round "
                    f"({scene.render.probe_samples} samples a texel, compute)",
                    sets * cube_bytes(face, PREFILTERED_FORMAT, layout.stored),
                )
            )
    if any(probe_prefilter(scene, i) is not None for i in probes):
        items.append(
            Item(
                "empty light list",
                True,
                "a dynamic map's prefiltered levels hold the sun already",
                lights.buffer_bytes(0),
            )
        )
    items.append(
        Item(
            f"probe face target {n}x{n}x6 ({PROBE_FORMAT}, depth)",
            True,
            "the six faces are drawn here in one pass, then copied into the cube",
            6 * (image_bytes(n, n, PROBE_FORMAT) + image_bytes(n, n, DEPTH_FORMAT)),
        )
    )
    items.append(
        Item(
            "probe face uniforms and capture blocks",
            True,
            "a camera for each face of each dynamic cube map (twice: reading the "
            "environment, and the world-space maps of the round before), the box it is "
            f"read as ({probe_box_rule(scene)}), and the frame's block for reading the maps",
            len(probes) * (2 * 6 * FRAME_BYTES + CAPTURE_BYTES) + FRAME_BYTES,
        )
    )
    return items


def make_plan(
    scene: Scene,
    env: HostEnvironment,
    meshes: Mapping[tuple, Mesh],
    *,
    float_output: bool,
    everything: bool = False,
) -> Plan:
    """The plan for ``scene`` with its prepared environment and meshes."""
    size, items = _cube_size(scene, env, everything)
    levels, why_levels = mip_levels(size), "everything on: the full chain"
    if not everything:
        levels, why_levels = needed_levels(scene, size)
    base = int(math.log2(env.size // size))
    items += _environment_items(scene, env, size, levels, base, why_levels)
    prefiltered, layout, item = _prefilter_item(scene, size, levels, everything)
    items.append(item)
    items.append(_lights_item(scene, env, size, prefiltered))
    depth, why_depth = _depth(scene, everything)
    target = target_format(
        float_output=float_output,
        lecture=scene.render.color == "lecture",
        supersample=scene.render.supersample,
    )
    items += _target_items(scene, target, depth, why_depth)
    items += _mesh_items(meshes)
    bg = scene.environment.background
    items += _pass_items(scene)
    probes, why_probes = probed_objects(scene)
    items += _probe_items(scene, probes, why_probes)
    return Plan(
        cube_size=size,
        cube_levels=levels,
        source_size=env.size,
        cube_format=env.format,
        target_format=target,
        depth=depth,
        skybox=bg,
        prefiltered=prefiltered,
        prefilter=layout,
        samples=scene.render.samples,
        draw_order=("objects", "skybox"),  # depth-tested: the sky only where no object is
        items=tuple(items),
        probes=probes,
        rounds=scene.render.bounces if probes else 0,
    )


def frame_passes(plan: Plan) -> list[str]:
    """The frame in the order the renderer records it."""
    draws = [d for d in plan.draw_order if d != "skybox" or plan.skybox]
    resolve = [f"resolve x{plan.samples}"] if plan.samples > 1 else []
    probes = (
        [
            f"dynamic cube maps ({plan.rounds} round(s) x {len(plan.probes)}: "
            "6 faces in one pass, mips)"
        ]
        if plan.probes
        else []
    )
    return [*probes, "clear", *draws, *resolve, "copy to readback"]


def format_plan(plan: Plan) -> str:
    lines = []
    for it in plan.items:
        mark = "+" if it.present else "-"
        mem = f"{it.bytes / 2**20:9.2f} MiB" if it.bytes else " " * 13
        when = " (while building)" if it.transient else ""
        lines.append(f"{mark} {it.name:56s} {mem}  {it.why}{when}")
    lines.append(f"  {'total device memory held':56s} {plan.memory / 2**20:9.2f} MiB")
    lines.append(f"  frame: {' -> '.join(frame_passes(plan))}")
    return "\n".join(lines)
