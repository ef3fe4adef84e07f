"""The resources a frame's passes declare (`vkenv.passes.base.Access`), each with what it is
and its description as the plan sizes it: format, size, levels, layers, samples, or a
buffer's bytes. The frame's `Resources` checks what a pass makes against the description
when the frame is built, so a pass cannot allocate what the plan did not count."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .. import lights
from ..formats import (
    DEPTH_FORMAT,
    PREFILTERED_FORMAT,
    PROBE_FORMAT,
    TRACED_LIGHT_FORMAT,
    fmt,
    mip_levels,
)
from ..uniforms import CAPTURE_BYTES, FRAME_BYTES

if TYPE_CHECKING:
    from ..records import Prepared


@dataclass(frozen=True)
class Description:
    """What a resource is on the device: ``kind`` "image" (every image it holds has this
    format, size, levels, layers and samples), "target" (a render target's colour) or
    "buffer" (at least ``bytes``). ``host``: a buffer the host writes, which the frame
    graph allocates itself from this description (its usage from the uses passes
    declare of it): the pass that writes it only fills it. ``graph``: an image the frame
    graph allocates itself from this description, its usage the uses the passes declare
    of it and ``also`` (what the host does outside the passes: `vkenv bake` reads levels
    back); the pass that writes it fills it."""

    kind: str
    format: str = ""
    width: int = 0
    height: int = 0
    levels: int = 1
    layers: int = 1
    samples: int = 1
    bytes: int = 0
    host: bool = False
    graph: bool = False
    also: tuple[str, ...] = ()

    def __str__(self) -> str:
        if self.kind == "buffer":
            return f"a buffer of at least {self.bytes} bytes"
        shape = f"{self.width}x{self.height} {self.format}"
        if self.kind == "image":
            shape += f", {self.levels} levels, {self.layers} layers"
        return shape + (f", x{self.samples}" if self.samples > 1 else "")


@dataclass(frozen=True)
class Resource:
    """name : what passes call it. what : in words. describe : its `Description` for a
    prepared scene (None: several objects of their own sizes, counted by its pass's items)."""

    name: str
    what: str
    describe: Callable[[Prepared], Description | None]


# What the surfaces' reader writes a pixel (shaders/glsl/gbuffer_read.comp: two vec4s).
GBUFFER_PIXEL_BYTES = 32
# What the running sum of an averaged picture holds a pixel (shaders/glsl/accumulate.comp:
# two vec4s, the sum and its compensation).
ACCUMULATED_PIXEL_BYTES = 32


def target_size(prepared: Prepared) -> tuple[int, int]:
    """The picture's target in pixels (render.supersample times the picture's)."""
    r = prepared.scene.render
    return r.width * r.supersample, r.height * r.supersample


def _environment(prepared: Prepared) -> Description:
    plan = prepared.plan
    n = plan.cube_size
    fmt_name, levels = plan.cube_format, plan.cube_levels
    return Description("image", fmt_name, n, n, levels, 6, graph=True, also=("transfer-src",))


def _prefiltered(prepared: Prepared) -> Description | None:
    plan = prepared.plan
    if not plan.prefiltered:
        return None
    n = max(1, plan.cube_size >> plan.prefilter.first)
    levels = plan.prefilter.stored
    return Description(
        "image", PREFILTERED_FORMAT, n, n, levels, 6, graph=True, also=("transfer-src",)
    )


def _traced_light(prepared: Prepared) -> Description | None:
    if not prepared.from_surfaces:
        return None
    w, h = target_size(prepared)
    return Description("image", TRACED_LIGHT_FORMAT, w, h, graph=True)


def _probes(prepared: Prepared) -> Description:
    n = prepared.scene.render.probe_size
    return Description("image", PROBE_FORMAT, n, n, mip_levels(n), 6)


def _colour(prepared: Prepared) -> Description:
    w, h = target_size(prepared)
    return Description("target", prepared.plan.target_format, w, h, samples=prepared.plan.samples)


def _depth(prepared: Prepared) -> Description | None:
    if not prepared.plan.depth:
        return None
    w, h = target_size(prepared)
    return Description("image", DEPTH_FORMAT, w, h, samples=prepared.plan.samples)


def _readback(prepared: Prepared) -> Description:
    w, h = target_size(prepared)
    return Description("buffer", bytes=w * h * fmt(prepared.plan.target_format).texel_bytes)


def _accumulated(prepared: Prepared) -> Description | None:
    if prepared.averaged <= 1:
        return None
    w, h = target_size(prepared)
    return Description("buffer", bytes=ACCUMULATED_PIXEL_BYTES * w * h)


def _block(nbytes: int) -> Callable[[Prepared], Description]:
    return lambda prepared: Description("buffer", bytes=nbytes, host=True)


def _records(prepared: Prepared) -> Description:
    from ..uniforms import material_records_bytes

    nbytes = material_records_bytes([p.record for p in prepared.objects])
    return Description("buffer", bytes=nbytes, host=True)


def _light_table(prepared: Prepared) -> Description | None:
    from ..envlight import table_bytes

    face = prepared.plan.light_table
    return Description("buffer", bytes=table_bytes(face), host=True) if face else None


def _none(prepared: Prepared) -> None:
    return None


RESOURCES: dict[str, Resource] = {
    r.name: r
    for r in (
        Resource("environment", "the environment's cube map with its mip chain", _environment),
        Resource(
            "prefiltered",
            "the GGX-prefiltered map (and the bright sources split off it)",
            _prefiltered,
        ),
        Resource(
            "light-list",
            "the bright sources evaluated per pixel (a storage buffer)",
            lambda p: Description(
                "buffer", bytes=lights.buffer_bytes(p.plan.light_rows), host=True
            ),
        ),
        Resource(
            "light-table",
            "the environment's light as traced paths draw directions from it (a storage "
            "buffer, vkenv/envlight.py)",
            _light_table,
        ),
        Resource("probe-maps", "the objects' dynamic cube maps, every round", _probes),
        Resource(
            "scene-rays",
            "what traced rays find their hits in: the scene's triangles, objects and BVH or "
            "acceleration structures",
            _none,
        ),
        Resource(
            "surface-maps",
            "the pbr objects' textures, the split-sum table and the irradiance cube",
            _none,
        ),
        Resource("frame-uniforms", "the Frame block: camera, exposure", _block(FRAME_BYTES)),
        Resource(
            "capture",
            "the environment's Capture block: its box, its prefiltered levels",
            _block(CAPTURE_BYTES),
        ),
        Resource(
            "gbuffer",
            "the surfaces the raster sees, one sample a pixel: normal, ids, depth (sampled)",
            _none,
        ),
        Resource(
            "traced-light",
            "the light traced paths carry to each pixel, traced from the surfaces (an image "
            "the objects pass reads: vkenv/passes/trace_surfaces.py)",
            _traced_light,
        ),
        Resource(
            "gbuffer-readback",
            "the surfaces as the host reads them (Renderer.surfaces)",
            lambda p: Description("buffer", bytes=GBUFFER_PIXEL_BYTES * math.prod(target_size(p))),
        ),
        Resource(
            "material-records",
            "every object's material record (a storage buffer, material_records.glsl)",
            _records,
        ),
        Resource("colour", "the picture's colour target (resolved, when multisampled)", _colour),
        Resource("depth", "the picture's depth buffer", _depth),
        Resource("readback", "the host-visible copy of the picture", _readback),
        Resource(
            "accumulated",
            "the running sum of an averaged picture's passes (a storage buffer the host reads)",
            _accumulated,
        ),
    )
}
# What leaves the frame (the host reads it): a pass is kept only where what it writes
# reaches one of these.
SINKS = ("readback", "gbuffer-readback", "accumulated")


def images_of(obj: Any) -> list[Any]:
    """The device images ``obj`` (a resource's object) holds: its ``images``, its
    ``image``, or itself."""
    held = getattr(obj, "images", None)
    if held is not None:
        return list(held)
    return [getattr(obj, "image", obj)]


def described(obj: Any) -> str:
    """What ``obj`` (a resource's device object) is, in `Description`'s words."""
    if hasattr(obj, "size") and not hasattr(obj, "width"):
        return f"a buffer of {obj.size} bytes"
    if hasattr(obj, "color_format"):
        s = f"{obj.width}x{obj.height} {obj.color_format}"
        return s + (f", x{obj.samples}" if obj.samples > 1 else "")
    return "; ".join(
        f"{i.width}x{i.height} {i.format}, {i.levels} levels, {i.layers} layers"
        + (f", x{i.samples}" if i.samples > 1 else "")
        for i in images_of(obj)
    )


def check_described(pass_name: str, name: str, obj: Any, prepared: Prepared) -> None:
    """Refuse ``obj`` as resource ``name`` where it is not what the plan describes."""
    want = RESOURCES[name].describe(prepared)
    if want is None or obj is None:
        return
    if want.kind == "buffer":
        ok = obj.size >= want.bytes
    elif want.kind == "target":
        got = (obj.color_format, obj.width, obj.height, obj.samples)
        ok = got == (want.format, want.width, want.height, want.samples)
    else:
        shape = (want.format, want.width, want.height, want.levels, want.layers, want.samples)
        ok = all(
            (i.format, i.width, i.height, i.levels, i.layers, i.samples) == shape
            for i in images_of(obj)
        )
    if not ok:
        raise ValueError(
            f"pass {pass_name!r} made {name!r} as {described(obj)}; the plan describes {want}"
        )
