"""The surfaces' target (a G-buffer): what the raster sees at each pixel, one sample a
pixel, kept for later passes to sample: the world-space normal (rgba16f), the ids (rgba32f:
view depth, object, material model, facing), what a traced pixel's paths start from (four
images) and the depth buffer (shaders/glsl/gbuffer.frag
says what each holds). Its render pass leaves all of them sampled, and its dependencies make
their writes visible to the fragment and compute stages after it."""

from __future__ import annotations

from typing import Any

from ..formats import (
    DEPTH_FORMAT,
    GBUFFER_COLOUR_FORMATS,
    GBUFFER_IDS_FORMAT,
    GBUFFER_NORMAL_FORMAT,
    GBUFFER_TRACE_FORMATS,
)
from . import sync
from .context import Context
from .resources import Composite, Handle, Image
from .target import _attachment
from .vk import call, vk

NORMAL_FORMAT, IDS_FORMAT = GBUFFER_NORMAL_FORMAT, GBUFFER_IDS_FORMAT
# the colour outputs in location order (shaders/glsl/gbuffer.frag), then the depth
COLOUR_FORMATS = GBUFFER_COLOUR_FORMATS


def _render_pass(ctx: Context) -> Handle:
    read = vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL
    attachments = [_attachment(f, 1, True, True, read) for f in (*COLOUR_FORMATS, DEPTH_FORMAT)]
    colour = vk.VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL
    n = len(COLOUR_FORMATS)
    refs = [vk.VkAttachmentReference(attachment=k, layout=colour) for k in range(n)]
    depth = vk.VkAttachmentReference(
        attachment=n, layout=vk.VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL
    )
    subpass = vk.VkSubpassDescription(
        pipelineBindPoint=vk.VK_PIPELINE_BIND_POINT_GRAPHICS,
        pColorAttachments=refs,
        pDepthStencilAttachment=depth,
    )
    # the last frame's reads end before the attachments are cleared and drawn; what is
    # drawn is read by the shaders after the pass
    dependencies = sync.pass_dependencies(("sampled",), ("colour", "depth"), ("sampled",))
    subpasses = [subpass]
    info = vk.VkRenderPassCreateInfo(
        pAttachments=attachments, pSubpasses=subpasses, pDependencies=dependencies
    )
    handle = call("vkCreateRenderPass", vk.vkCreateRenderPass, ctx.device, info, None)
    return Handle(ctx, "pass-surfaces", handle, vk.vkDestroyRenderPass)


class SurfaceTarget(Composite):
    """The images at ``width`` x ``height``, their render pass and framebuffer; drawn into
    as a render target is (`vkenv.gpu.frame.RenderPassRecord`), with `COLOUR_FORMATS`'
    outputs."""

    layers, multiview, samples, outputs, encoded = 1, False, 1, len(COLOUR_FORMATS), False
    color_format = NORMAL_FORMAT  # the first output's (pipelines are keyed by it)

    def __init__(self, ctx: Context, width: int, height: int):
        super().__init__()
        self.ctx, self.width, self.height = ctx, width, height
        try:
            self.render_pass = self._own(_render_pass(ctx))
            usage = ("color", "sampled")
            self.normal = self._own(
                Image(ctx, "surface-normal", width, height, NORMAL_FORMAT, usage)
            )
            self.ids = self._own(Image(ctx, "surface-ids", width, height, IDS_FORMAT, usage))
            # what a traced pixel's path from its centre starts from: the interpolated
            # normal, the triangle's own (gbuffer.frag locations 2-3)
            self.trace = [
                self._own(Image(ctx, f"surface-trace-{k}", width, height, f, usage))
                for k, f in enumerate(GBUFFER_TRACE_FORMATS)
            ]
            self.depth = self._own(
                Image(ctx, "surface-depth", width, height, DEPTH_FORMAT, ("depth", "sampled"))
            )
            views = [image.view for image in self.images]
            info = vk.VkFramebufferCreateInfo(
                renderPass=self.render_pass.handle,
                pAttachments=views,
                width=width,
                height=height,
                layers=1,
            )
            fb = call("vkCreateFramebuffer", vk.vkCreateFramebuffer, ctx.device, info, None)
            self.framebuffer = self._own(Handle(ctx, "surfaces-fb", fb, vk.vkDestroyFramebuffer))

            def ready(cb: Any) -> None:  # sampled between frames, as the pass leaves them
                for image in self.images:
                    sync.use(cb, image, "sampled")

            ctx.submit("surfaces ready", ready)
        except BaseException:
            self.destroy()
            raise

    @property
    def images(self) -> list[Image]:
        return [self.normal, self.ids, *self.trace, self.depth]

    def begin(
        self, cb: Any, clear: tuple[float, ...], area: tuple[int, int, int, int] | None = None
    ) -> None:
        """Begin the render pass over the whole target: every output cleared to 0, the
        depth to 0 (the far plane, reversed)."""
        zero = vk.VkClearValue(color=vk.VkClearColorValue(float32=[0.0, 0.0, 0.0, 0.0]))
        none = vk.VkClearValue(color=vk.VkClearColorValue(uint32=[0, 0, 0, 0]))
        far = vk.VkClearValue(depthStencil=vk.VkClearDepthStencilValue(depth=0.0, stencil=0))
        clears = [none if f.endswith("ui") else zero for f in COLOUR_FORMATS] + [far]
        rect = vk.VkRect2D(
            offset=vk.VkOffset2D(x=0, y=0),
            extent=vk.VkExtent2D(width=self.width, height=self.height),
        )
        info = vk.VkRenderPassBeginInfo(
            renderPass=self.render_pass.handle,
            framebuffer=self.framebuffer.handle,
            renderArea=rect,
            pClearValues=clears,
        )
        vk.vkCmdBeginRenderPass(cb, info, vk.VK_SUBPASS_CONTENTS_INLINE)
        viewport = vk.VkViewport(
            x=0.0, y=0.0, width=float(self.width), height=float(self.height), minDepth=0.0,
            maxDepth=1.0,
        )  # fmt: skip
        viewports, scissors = [viewport], [rect]
        vk.vkCmdSetViewport(cb, 0, 1, viewports)
        vk.vkCmdSetScissor(cb, 0, 1, scissors)

    def end(self, cb: Any) -> None:
        """End the render pass begun on ``cb``, after its draws."""
        vk.vkCmdEndRenderPass(cb)

    def finished(self) -> None:
        """The render pass has ended: every image is left sampled."""
        for image in self.images:
            sync.after_render_pass(image, "sampled")
