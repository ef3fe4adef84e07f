"""What a scene needs: the resources and passes that render it as well as everything-on, each
with the reason it is there (or is left out) and its memory.

Pure: the plan is made from the scene and what is known of its environment before any GPU
work, and `vkenv.Renderer` follows it. ``everything=True`` gives the plan with nothing left
out, for comparison.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .cubemap import TEXEL_BYTES, cube_bytes, mip_levels
from .scene import Scene

CONVEX_SHAPES = ("sphere", "cube")


@dataclass(frozen=True)
class Item:
    """One resource or pass: present or left out, why, and its device memory in bytes."""

    name: str
    present: bool
    why: str
    bytes: int = 0


@dataclass(frozen=True)
class Plan:
    cube_size: int  # face size of the cube as sampled
    cube_levels: int  # mip levels allocated and generated
    source_size: int  # face size of the environment as given
    depth: bool
    skybox: bool
    prefiltered: bool
    items: tuple[Item, ...] = field(default=())

    @property
    def base_level(self) -> int:
        """Levels of the source's chain skipped because the screen cannot show them."""
        return int(math.log2(self.source_size // self.cube_size)) if self.cube_size else 0

    @property
    def memory(self) -> int:
        return sum(i.bytes for i in self.items if i.present)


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
    reasons, need = [], 1
    for i, o in enumerate(scene.objects):
        m = o.material
        curved = o.shape != "cube"
        if m.model == "lod" or (m.model == "blend" and not curved):
            n = min(full, math.ceil(m.lod) + 1)
            reasons.append(f"objects[{i}] reads level {m.lod:g}")
        elif m.model in ("mirror", "blend") and curved:
            # blend reads texture() too, with its implicit level of detail.
            n = full
            reasons.append(
                f"objects[{i}] ({m.model}) is curved: near its silhouette the "
                "implicit level of detail reaches the last level"
            )
        elif (
            m.model == "mirror" or (m.model == "mc" and not m.filtered) or (m.model == "direction")
        ):
            n = 1  # a flat mirror's footprint is the pixel's, counted with the skybox below
        else:
            n = full
            reasons.append(f"objects[{i}] ({m.model}) samples the whole chain")
        need = max(need, n)
    flat_mirror = any(
        o.material.model in ("mirror", "blend") and o.shape == "cube" for o in scene.objects
    )
    if scene.environment.background or flat_mirror:
        # The skybox and flat mirrors minify the cube by the pixel's angle over a texel's.
        lod = math.log2(max(1.0, size / footprint_size(scene)))
        n = min(full, math.ceil(lod) + 2)  # +1 for trilinear's upper level, +1 margin
        need = max(need, n)
        reasons.append(f"the skybox's footprint reaches level {math.ceil(lod)}")
    return need, "; ".join(reasons) or "no material reads a blurred level"


def make_plan(
    scene: Scene,
    *,
    source_size: int,
    hdr: bool,
    equirect: bool,
    float_output: bool,
    everything: bool = False,
    cube_format: str | None = None,
) -> Plan:
    """The plan for ``scene`` whose environment has faces of ``source_size``."""
    r, env, objs = scene.render, scene.environment, scene.objects
    fmt = cube_format or ("rgba16f" if hdr or equirect else "rgba8-srgb")
    items: list[Item] = []
    size = source_size
    fit = footprint_size(scene)
    if not everything and source_size > 2 * fit and not equirect:
        size = source_size
        while size > 2 * fit and size % 2 == 0:
            size //= 2
        items.append(
            Item(
                "smaller cube",
                True,
                f"the image's pixels span {90 / fit:.3f} "
                f"degrees, a {source_size}² face's texels {90 / source_size:.3f}: "
                f"the top levels down to {size}² cannot be seen (override: "
                "--everything)",
            )
        )
    levels = mip_levels(size)
    why_levels = "everything on: the full chain"
    if not everything:
        levels, why_levels = needed_levels(scene, size)
    items.append(
        Item(
            f"cube {size}² {fmt}, {levels} of {mip_levels(size)} levels",
            True,
            why_levels,
            cube_bytes(size, fmt, levels),
        )
    )
    items.append(
        Item(
            "equirect conversion (compute)",
            equirect,
            "the source is an equirect image" if equirect else "the source is six faces",
        )
    )
    uses_prefilter = any(o.material.model == "prefiltered" for o in objs)
    prefiltered = uses_prefilter or everything
    pre_bytes = cube_bytes(source_size, "rgba16f", min(6, mip_levels(source_size)))
    items.append(
        Item(
            "GGX-prefiltered cube (compute)",
            prefiltered,
            "a prefiltered material reads it"
            if uses_prefilter
            else ("everything on" if everything else "no material reads it"),
            pre_bytes if prefiltered else 0,
        )
    )
    convex_alone = len(objs) <= 1 and all(o.shape in CONVEX_SHAPES for o in objs)
    depth = everything or not convex_alone
    px = r.width * r.height
    target = "rgba32f" if float_output else "rgba8-srgb"
    items.append(
        Item(
            "depth buffer",
            depth,
            (
                "everything on"
                if everything and convex_alone
                else "objects can hide each other or themselves"
            )
            if depth
            else "one convex object, back faces culled: nothing can hide anything",
            4 * px * r.samples if depth else 0,
        )
    )
    items.append(
        Item(
            f"multisampled colour x{r.samples}",
            r.samples > 1,
            "asked for (render.samples)" if r.samples > 1 else "not asked for",
            TEXEL_BYTES[target] * px * r.samples if r.samples > 1 else 0,
        )
    )
    items.append(
        Item(
            "float target (rgba32f)" if float_output else "sRGB 8-bit target",
            True,
            "float output asked for (.exr, .npy)"
            if float_output
            else "PNG output: 8-bit after tone mapping",
            TEXEL_BYTES[target] * px * 2,
        )
    )
    items.append(
        Item(
            "skybox pass",
            env.background,
            "the background is visible" if env.background else "environment.background = false",
        )
    )
    models = sorted({o.material.model for o in objs})
    items.append(
        Item(
            f"pipelines: {', '.join(models) or 'none'}",
            bool(models),
            "one variant per material model present (specialization constants)",
        )
    )
    return Plan(
        cube_size=size,
        cube_levels=levels,
        source_size=source_size,
        depth=depth,
        skybox=env.background,
        prefiltered=prefiltered,
        items=tuple(items),
    )


def format_plan(plan: Plan) -> str:
    lines = []
    for it in plan.items:
        mark = "+" if it.present else "-"
        mem = f"{it.bytes / 2**20:9.2f} MiB" if it.bytes else " " * 13
        lines.append(f"{mark} {it.name:48s} {mem}  {it.why}")
    lines.append(f"  {'total device memory':48s} {plan.memory / 2**20:9.2f} MiB")
    return "\n".join(lines)
