"""The surfaces the raster sees (a G-buffer), for later passes to sample: every object drawn
once more, one sample a pixel, writing its world-space shading normal (a pbr mesh's bent
by its normal map, as its shading bends it), view depth, object number, material model
and facing, where a traced pixel's path from its centre starts (its interpolated normal
and the triangle's own), and the depth buffer (shaders/glsl/gbuffer.frag), into images
left sampled (`vkenv.gpu.gbuffer.SurfaceTarget`). The graph keeps the pass only where
a later pass reads ``gbuffer``: the compute pass tracing from the surfaces
(`vkenv.passes.trace_surfaces`), and the reader that copies them to the host for
`vkenv.Renderer.surfaces`; elsewhere it is culled."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..formats import (
    DEPTH_FORMAT,
    GBUFFER_COLOUR_FORMATS,
    GBUFFER_IDS_FORMAT,
    GBUFFER_NORMAL_FORMAT,
    GBUFFER_TRACE_FORMATS,
    image_bytes,
)
from ..variants import Variant
from .base import Access, Item, Pass
from .pixels import PixelProgram
from .resources import GBUFFER_PIXEL_BYTES as PIXEL_BYTES
from .resources import target_size
from .scene import frame_set_uses
from .surfaces import surface_inputs

if TYPE_CHECKING:
    from ..records import Prepared

NORMAL_FORMAT, IDS_FORMAT = GBUFFER_NORMAL_FORMAT, GBUFFER_IDS_FORMAT
READ_BINDINGS = (
    (0, "sampler", ("comp",)),
    (1, "sampler", ("comp",)),
    (2, "sampler", ("comp",)),
    (3, "storage-buffer", ("comp",)),
)


def gbuffer_bytes(prepared: Prepared) -> int:
    w, h = target_size(prepared)
    fmts = (*GBUFFER_COLOUR_FORMATS, DEPTH_FORMAT)
    return sum(image_bytes(w, h, f) for f in fmts)


class GBufferPass(Pass):
    """Draw every object into the surfaces' target (its own render pass, before the
    picture's)."""

    name = "g-buffer"

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        """The frame's set, the pbr textures (where an object is pbr: its normal map), and
        the surfaces' target."""
        pbr = any(o.surface for o in prepared.objects)
        maps = (Access("surface-maps", "sampled"),) if pbr else ()
        return (*frame_set_uses(), *maps, Access("gbuffer", "colour"), Access("gbuffer", "depth"))

    def items(self, prepared: Prepared) -> list[Item]:
        w, h = target_size(prepared)
        return [
            Item(
                f"surfaces (G-buffer) {w}x{h}: normal {NORMAL_FORMAT}, ids {IDS_FORMAT}, "
                f"where traced paths start {', '.join(GBUFFER_TRACE_FORMATS)}, "
                f"depth {DEPTH_FORMAT}",
                True,
                "what the raster sees at each pixel, for the passes that sample it",
                gbuffer_bytes(prepared),
            )
        ]

    def build(self, frame: Any) -> None:
        from ..gpu.gbuffer import SurfaceTarget

        w, h = target_size(frame.prepared)
        frame.res["gbuffer"] = frame.own(SurfaceTarget(frame.ctx, w, h))

    def records(self, frame: Any) -> list[Any]:
        from ..gpu.frame import MeshDraw, RenderPassRecord

        target = frame.res["gbuffer"]
        draws = []
        for i, p in enumerate(frame.prepared.objects):
            vb, ib, count = frame.mesh(p.mesh_key)
            vertex = p.variant  # its geometry, and a pbr mesh's uv and tangent
            fragment = Variant("gbuffer", geometry=vertex.geometry, shading=vertex.shading)
            culls = frame.culls(i)
            pipeline = frame.pipeline(vertex, p.constants, culls, target, fragment, p.mirrored)
            extra = surface_inputs(frame, i)
            draws.append(MeshDraw(pipeline, vb, ib, count, p.push, **extra))
        base = frame.environment_set(frame.res["frame-uniforms"])
        return [RenderPassRecord(target, (0.0,) * 4, frame.layout, base, tuple(draws))]


class SurfacesReadPass(Pass):
    """Sample the surfaces in a compute pass and pack them into a buffer the host reads
    (`vkenv.Renderer.surfaces`); kept where the renderer is asked for them."""

    name = "g-buffer readback"

    def kept(self, prepared: Prepared) -> bool:
        return prepared.surfaces

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        return (Access("gbuffer", "sampled"), Access("gbuffer-readback", "storage-write"))

    def items(self, prepared: Prepared) -> list[Item]:
        w, h = target_size(prepared)
        if not prepared.surfaces:
            return [Item("surfaces readback", False, "not asked for (Renderer(surfaces=True))")]
        return [
            Item(
                "surfaces readback (compute, storage buffer)",
                True,
                "the surfaces sampled and copied out for Renderer.surfaces",
                w * h * PIXEL_BYTES,
            )
        ]

    def build(self, frame: Any) -> None:
        from ..gpu.compute import ComputeProgram
        from ..gpu.resources import Buffer, Sampler

        ctx = frame.ctx
        w, h = target_size(frame.prepared)
        target = frame.res["gbuffer"]
        program = frame.own(ComputeProgram(ctx, "gbuffer_read.comp", READ_BINDINGS, 8))
        sampler = frame.own(Sampler(ctx, "surfaces-sampler", max_lod=0.0, nearest=True))
        buf = frame.own(Buffer(ctx, "surfaces", w * h * PIXEL_BYTES, ("storage",), host=True))
        d = program.descriptor_set("surfaces-read")
        for b, image in enumerate((target.normal, target.ids, target.depth)):
            d.write_image(b, image.view, sampler)
        d.write_uniform(3, buf, buf.size, "storage-buffer")
        frame.res["gbuffer-readback"] = PixelProgram(program, d, buf)

    def records(self, frame: Any) -> list[Any]:
        return frame.res["gbuffer-readback"].records(frame.prepared)
