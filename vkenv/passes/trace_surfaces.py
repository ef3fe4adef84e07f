"""Traced reflections from the surfaces the raster saw (``render.trace_stage = compute``):
a compute pass, one invocation a pixel, reads the surfaces pass's images (`vkenv.passes.
gbuffer`: where each pixel's paths start) and traces the paths of each pixel a traced
object covers at its centre (shaders/glsl/trace_surfaces.comp), into the ``traced-light``
image. The objects pass then draws a traced object's pixels from that image where the
surfaces saw the same object's same side at the centre, and traces the rest itself (an
edge whose centre another object, or none, covers: reflect.frag's TRACE_READ), so a
multisampled pixel's paths are traced once, not once a triangle covering it.

Its set 2 (`BINDINGS`): the surfaces' ids and the two images of where a path from the
pixel's centre starts (the others meet the object along the eye's rays through their
points, made from the camera), and the light written; sets 0 and 1 are the frame's and
the traced scene's, as the traced fragment stage binds them. Set 1 of a traced pipeline
gains the ids and the light (`READ_BINDINGS`) for the fragment stage.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..formats import GBUFFER_TRACE_FORMATS, TRACED_LIGHT_FORMAT, image_bytes
from ..variants import Variant
from .base import Access, Item, Pass
from .pixels import GROUP
from .resources import target_size
from .scene import frame_set_uses

if TYPE_CHECKING:
    from ..records import Prepared

# the ids (gbuffer.frag location 1), the traced normal and the triangle's own (locations
# 2-3), the light written
LIGHT_BINDING = 1 + len(GBUFFER_TRACE_FORMATS)
BINDINGS = (
    *((b, "sampler", ("comp",)) for b in range(LIGHT_BINDING)),
    (LIGHT_BINDING, "storage-image", ("comp",)),
)
# set 1's bindings the fragment stage reads the compute pass's light by (reflect.frag
# TRACE_READ): the surfaces' ids, the light
READ_BINDINGS = (
    (6, "sampler", ("frag",)),
    (7, "sampler", ("frag",)),
)


def traced_light_bytes(prepared: Prepared) -> int:
    w, h = target_size(prepared)
    return image_bytes(w, h, TRACED_LIGHT_FORMAT)


@dataclass(frozen=True, eq=False)
class TracedLight:
    """The ``traced-light`` resource: the image (graph-made from the plan's description)
    and the program that writes it."""

    image: Any
    program: Any  # a `vkenv.gpu.compute.SetsProgram`
    own: Any  # its set


class TraceSurfacesPass(Pass):
    """Trace each traced pixel's paths from the surfaces into ``traced-light``."""

    name = "trace from surfaces"

    def kept(self, prepared: Prepared) -> bool:
        return prepared.from_surfaces

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        return (
            *frame_set_uses(),
            Access("scene-rays", "storage-read"),
            Access("gbuffer", "sampled"),
            Access("traced-light", "storage-write"),
        )

    def items(self, prepared: Prepared) -> list[Item]:
        w, h = target_size(prepared)
        if not prepared.from_surfaces:
            why = (
                "render.trace_stage = fragment: the fragment stage traces every pixel"
                if prepared.trace is not None
                else "render.reflections = maps: no ray is traced"
            )
            return [Item("traced light from the surfaces", False, why)]
        return [
            Item(
                f"traced light {w}x{h} ({TRACED_LIGHT_FORMAT}, compute)",
                True,
                "each traced pixel's paths traced once from the surfaces the raster saw "
                "(render.trace_stage = compute), read by the objects pass",
                traced_light_bytes(prepared),
            )
        ]

    def build(self, frame: Any) -> None:
        from ..gpu import sync
        from ..gpu.compute import SetsProgram
        from ..gpu.resources import Sampler

        ctx, prepared = frame.ctx, frame.prepared
        rays, surfaces = frame.res["scene-rays"], frame.res["gbuffer"]
        light = frame.res["traced-light"]
        ctx.submit("traced light ready", lambda cb: sync.use(cb, light, "sampled", discard=True))
        name = Variant("trace_surfaces", traversal=rays.traversal).stage("comp")
        layouts = (frame.set_layout, rays.set_layout)
        program = frame.own(
            SetsProgram(ctx, name, layouts, BINDINGS, 8, tuple(constants(prepared).compiled()))
        )
        sampler = frame.own(Sampler(ctx, "trace-surfaces-sampler", max_lod=0.0, nearest=True))
        own = program.descriptor_set("trace-surfaces")
        for b, image in enumerate((surfaces.ids, *surfaces.trace)):
            own.write_image(b, image.view, sampler)
        own.write_image(LIGHT_BINDING, light.view, None, sync.layout("storage-write"))
        # the fragment stage's reads, in the traced scene's set
        rays.descriptors.write_image(6, surfaces.ids.view, sampler)
        rays.descriptors.write_image(7, light.view, sampler)
        frame.res["traced-light"] = TracedLight(light, program, own)

    def records(self, frame: Any) -> list[Any]:
        """The light image to storage, then the dispatch over the picture: in pieces of
        `vkenv.budget.SUBMIT_WORK` at most (every path taking every bounce, with its
        shadow ray where it draws by the light), one submission each."""
        from ..budget import RAY_WORK
        from ..gpu.compute import dispatch_chunks
        from ..gpu.frame import DispatchRecord, SubmitBreak, UseRecord

        w, h = target_size(frame.prepared)
        groups = (math.ceil(w / GROUP), math.ceil(h / GROUP), 1)
        light = frame.res["traced-light"]
        sets = (
            frame.environment_set(frame.res["frame-uniforms"]),
            frame.res["scene-rays"].descriptors,
            light.own,
        )
        rays = constants(frame.prepared).rays
        push = struct.pack("<2i", w, h)
        out: list[Any] = [UseRecord(light.image, "storage-write", discard=True)]
        for k, (base, count) in enumerate(dispatch_chunks(groups, GROUP * GROUP * RAY_WORK * rays)):
            out += [SubmitBreak()] if k else []
            out.append(DispatchRecord(light.program, sets, push, count, base))
        return out


def constants(prepared: Prepared) -> Any:
    """The pass's constants: the traced objects' (bounces, light sampling, the BRDFs and
    box projection are the scene's), with the paths of an object that takes several (its
    program is specialised on `ShaderConstants.compiled`: the counts come from the Frame
    block, `Prepared.trace_counts`)."""
    first = prepared.objects[prepared.traced.traced[0]].constants
    return first._replace(trace_samples=prepared.trace_counts[1]).for_target(1)
