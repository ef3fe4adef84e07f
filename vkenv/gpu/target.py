"""Offscreen render target: colour (optionally multisampled and resolved), depth, the render
pass and framebuffer, and a host buffer the finished image is copied into for readback."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..colour import linear_to_srgb
from ..formats import DEPTH_FORMAT, SHADER_ENCODED, fmt, shader_encoded
from . import sync
from .context import Context
from .formats import FORMATS, SAMPLE_COUNTS
from .resources import Buffer, Composite, Handle, Image
from .vk import call, vk


def encoded_clear(clear: list[float]) -> list[float]:
    """An RGBA clear colour as an encoded target's samples store it: RGB clamped and
    sRGB-encoded, alpha linear (what clearing the sRGB format itself stores)."""
    return [*(float(v) for v in linear_to_srgb(clear[:3])), clear[3]]


# An attachment's load: True clears it, False leaves it undefined, "load" keeps it.
LOAD_OPS = {
    True: vk.VK_ATTACHMENT_LOAD_OP_CLEAR,
    False: vk.VK_ATTACHMENT_LOAD_OP_DONT_CARE,
    "load": vk.VK_ATTACHMENT_LOAD_OP_LOAD,
}


def _attachment(
    fmt: str, samples: int, load: bool | str, store: bool, final: int, initial: int | None = None
) -> Any:
    return vk.VkAttachmentDescription(
        format=FORMATS[fmt],
        samples=SAMPLE_COUNTS[samples],
        loadOp=LOAD_OPS[load],
        storeOp=vk.VK_ATTACHMENT_STORE_OP_STORE if store else vk.VK_ATTACHMENT_STORE_OP_DONT_CARE,
        stencilLoadOp=vk.VK_ATTACHMENT_LOAD_OP_DONT_CARE,
        stencilStoreOp=vk.VK_ATTACHMENT_STORE_OP_DONT_CARE,
        initialLayout=vk.VK_IMAGE_LAYOUT_UNDEFINED if initial is None else initial,
        finalLayout=final,
    )


def _multiview(views: int) -> tuple[Any, Any]:
    """The view masks (C data, to hold across the call: the bindings keep no nested array
    alive) and the multiview info of a pass drawing ``views`` views (None for one)."""
    masks = vk.ffi.new("uint32_t[1]", [(1 << views) - 1])
    if views <= 1:
        return masks, None
    info = vk.VkRenderPassMultiviewCreateInfo(
        subpassCount=1, pViewMasks=masks, correlationMaskCount=1, pCorrelationMasks=masks
    )
    return masks, info


# The uses a picture's attachments meet around its render passes: before, the band above,
# the last frame's draws and its copy to the host; during, the draws; after, the copy (or,
# for an encoded target's samples, its resolve pass loading them as a colour attachment).
BEFORE, DURING = ("colour", "depth", "transfer-src"), ("colour", "depth")


def _dependencies(after: str = "transfer-src") -> list[Any]:
    """The dependencies of a picture's render pass, the same in every pass of a target."""
    return sync.pass_dependencies(BEFORE, DURING, (after,), kept=("colour",))


class RenderPass(Handle):
    """Clear colour (and depth), draw, leave the single-sample colour ready to copy.
    Attachments in order: colour, depth if any, resolve target if multisampled. With
    ``keep`` the single-sample colour keeps what an earlier pass left outside the render
    area (a frame drawn in bands: `RenderTarget.begin`). With ``views`` > 1 it is a
    multiview pass: every draw is drawn into layers 0..views-1 of the attachments, the
    shaders reading gl_ViewIndex. With ``encoded`` (the UNORM format a multisampled sRGB
    colour keeps its samples in, `vkenv.formats.SHADER_ENCODED`) it draws the samples,
    stored encoded, and leaves their resolve to a `ResolvePass`."""

    kind = "RenderPass"

    def __init__(
        self,
        ctx: Context,
        color: str,
        samples: int,
        depth: bool = True,
        keep: bool = False,
        views: int = 1,
        encoded: str | None = None,
    ):
        ms = samples > 1
        transfer = vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL
        kept = transfer if keep else None
        color_final = vk.VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL if ms else transfer
        color_att = _attachment(
            encoded or color, samples, True, not ms or bool(encoded), color_final,
            None if ms else kept,
        )  # fmt: skip
        depth_att = _attachment(
            DEPTH_FORMAT, samples, True, False, vk.VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL
        )
        attachments = [color_att, depth_att] if depth else [color_att]
        attach = vk.VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL
        depth_layout = vk.VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL
        depth_ref = vk.VkAttachmentReference(attachment=1, layout=depth_layout) if depth else None
        color_refs = [vk.VkAttachmentReference(attachment=0, layout=attach)]
        resolve_refs = []
        if ms and not encoded:
            attachments.append(_attachment(color, 1, False, True, transfer, kept))
            last = len(attachments) - 1
            resolve_refs = [vk.VkAttachmentReference(attachment=last, layout=attach)]
        subpass = vk.VkSubpassDescription(
            pipelineBindPoint=vk.VK_PIPELINE_BIND_POINT_GRAPHICS,
            pColorAttachments=color_refs,
            pResolveAttachments=resolve_refs or None,
            pDepthStencilAttachment=depth_ref,
        )
        subpasses = [subpass]
        dependencies = _dependencies("colour" if encoded else "transfer-src")
        _masks, multiview = _multiview(views)  # the masks held until the call returns
        info = vk.VkRenderPassCreateInfo(
            pAttachments=attachments,
            pSubpasses=subpasses,
            pDependencies=dependencies,
            pNext=multiview,
        )
        handle = call("vkCreateRenderPass", vk.vkCreateRenderPass, ctx.device, info, None)
        del _masks
        label = f"pass-{color}-x{samples}{'' if depth else '-nodepth'}{'-keep' if keep else ''}"
        label += f"-{views}views" if views > 1 else ""
        label += f"-encoded-{encoded}" if encoded else ""
        super().__init__(ctx, label, handle, vk.vkDestroyRenderPass)


class ResolvePass(Handle):
    """The resolve of an encoded target's samples (`RenderPass` with ``encoded``): no draw,
    its samples loaded through a view in the sRGB format ``color`` (each decoded), the
    pass's resolve averaging them in linear light into the single-sample colour, which
    is left ready to copy (with ``keep``, keeping what an earlier band left outside the
    render area)."""

    kind = "RenderPass"

    def __init__(self, ctx: Context, color: str, samples: int, keep: bool = False):
        transfer = vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL
        attach = vk.VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL
        attachments = [
            _attachment(color, samples, "load", False, attach, attach),  # the samples
            _attachment(color, 1, False, True, transfer, transfer if keep else None),
        ]
        color_refs = [vk.VkAttachmentReference(attachment=0, layout=attach)]
        resolve_refs = [vk.VkAttachmentReference(attachment=1, layout=attach)]
        subpass = vk.VkSubpassDescription(
            pipelineBindPoint=vk.VK_PIPELINE_BIND_POINT_GRAPHICS,
            pColorAttachments=color_refs,
            pResolveAttachments=resolve_refs,
        )
        subpasses = [subpass]
        dependencies = sync.pass_dependencies(("colour", "transfer-src"), ("colour",),
                                              ("transfer-src",))  # fmt: skip
        info = vk.VkRenderPassCreateInfo(
            pAttachments=attachments, pSubpasses=subpasses, pDependencies=dependencies
        )
        handle = call("vkCreateRenderPass", vk.vkCreateRenderPass, ctx.device, info, None)
        label = f"resolve-{color}-x{samples}{'-keep' if keep else ''}"
        super().__init__(ctx, label, handle, vk.vkDestroyRenderPass)


class RenderTarget(Composite):
    """Images, framebuffer and readback buffer of one size, format and sample count. With
    ``layers`` > 1 its images and framebuffer have that many layers, every draw recorded
    into it is instanced once a layer (the `.layered` shaders send instance i to layer i),
    or with ``multiview`` drawn once into every layer as the views of a multiview pass (the
    `.multiview` shaders read gl_ViewIndex), and it has no readback buffer (a dynamic cube
    map's faces: `vkenv.gpu.probe`). A multisampled sRGB picture keeps its samples
    ``encoded`` (`vkenv.formats.SHADER_ENCODED`: the pipelines drawing into it encode,
    `for_target`) and resolves them in a `ResolvePass` of its own after the draws."""

    def __init__(
        self,
        ctx: Context,
        width: int,
        height: int,
        color: str,
        samples: int,
        depth: bool = True,
        layers: int = 1,
        multiview: bool = False,
    ):
        self.ctx, self.width, self.height = ctx, width, height
        self.color_format, self.samples, self.has_depth = color, samples, depth
        self.layers, self.multiview = layers, multiview and layers > 1
        self.encoded = shader_encoded(color, samples) and layers == 1
        # the format its samples are stored in (encoded, or the colour's own)
        self.sample_format = SHADER_ENCODED[color] if self.encoded else color
        self.dtype = fmt(color).dtype
        super().__init__()
        try:
            self._build()
        except BaseException:
            self.destroy()
            raise

    def _build(self) -> None:
        ctx, w, h, s, n = self.ctx, self.width, self.height, self.samples, self.layers
        views = n if self.multiview else 1
        encoded = self.sample_format if self.encoded else None
        self.render_pass = self._own(
            RenderPass(ctx, self.color_format, s, self.has_depth, views=views, encoded=encoded)
        )
        self.keep_pass: RenderPass | None = None  # made for the first frame drawn in bands
        # an encoded target's resolve passes and framebuffers (the first frame's, a band's)
        self._resolves: dict[bool, tuple[ResolvePass, Handle]] = {}
        self._resolve_next: tuple[ResolvePass, Handle, Any] | None = None  # begun, to end
        if s > 1:
            self.msaa = self._own(
                Image(
                    ctx,
                    "color-msaa",
                    w,
                    h,
                    self.sample_format,
                    ("color",) if encoded else ("color", "transient"),
                    layers=n,
                    samples=s,
                    also=self.color_format if encoded else None,
                )
            )
        self.color = self._own(
            Image(ctx, "color", w, h, self.color_format, ("color", "transfer-src"), layers=n)
        )
        attachments = [self.msaa.view] if s > 1 else [self.color.view]
        self.depth = None
        if self.has_depth:
            self.depth = self._own(
                Image(ctx, "depth", w, h, DEPTH_FORMAT, ("depth", "transient"), layers=n, samples=s)
            )
            attachments.append(self.depth.view)
        if s > 1 and not encoded:
            attachments.append(self.color.view)
        layers = 1 if self.multiview else n  # a multiview pass's views are the layers
        self.framebuffer = self._framebuffer(self.render_pass, attachments, layers)
        if encoded:
            self._add_resolve(keep=False)
        self.readback = None
        if n == 1:
            size = w * h * self.color.texel_bytes
            usage = ("transfer-dst", "storage")  # storage: an averaged picture's sum reads it
            self.readback = self._own(Buffer(ctx, "readback", size, usage, host=True))
        # between frames the colour is what the render pass leaves (a transfer source): a
        # recorded frame finds it so and leaves it so, and a band after the first keeps it
        ctx.submit(f"{self.color.label} ready", lambda cb: sync.use(cb, self.color, "transfer-src"))

    def _framebuffer(self, render_pass: Any, attachments: list, layers: int) -> Handle:
        info = vk.VkFramebufferCreateInfo(
            renderPass=render_pass.handle,
            pAttachments=attachments,
            width=self.width,
            height=self.height,
            layers=layers,
        )
        fb = call("vkCreateFramebuffer", vk.vkCreateFramebuffer, self.ctx.device, info, None)
        return self._own(Handle(self.ctx, "framebuffer", fb, vk.vkDestroyFramebuffer))

    def _add_resolve(self, keep: bool) -> None:
        resolve = self._own(ResolvePass(self.ctx, self.color_format, self.samples, keep))
        both = [self.msaa.also_view, self.color.view]
        self._resolves[keep] = (resolve, self._framebuffer(resolve, both, 1))

    def _band_pass(self) -> RenderPass:
        """The pass of a band after the first (it keeps what those before drew), made once;
        an encoded target's resolve keeps them too."""
        if self.color.uses[0] != "transfer-src":  # the keeping pass's initial layout
            raise RuntimeError(f"a band of {self.color.label} begun before the first")
        if self.keep_pass is None:
            self.keep_pass = self._own(
                RenderPass(
                    self.ctx,
                    self.color_format,
                    self.samples,
                    self.has_depth,
                    keep=True,
                    views=self.layers if self.multiview else 1,
                    encoded=self.sample_format if self.encoded else None,
                )
            )
            if self.encoded:
                self._add_resolve(keep=True)
        return self.keep_pass

    def begin(
        self, cb: Any, clear: tuple[float, ...], area: tuple[int, int, int, int] | None = None
    ) -> None:
        """Begin the render pass; ``clear`` is RGB (opaque) or RGBA. ``area`` (x0, y0,
        x1, y1) limits the pass to a piece of the frame (render area and scissor): the
        first piece starts the frame, a later one keeps what the pieces before drew."""
        x0, y0, x1, y1 = area if area is not None else (0, 0, self.width, self.height)
        render_pass = self._band_pass() if y0 > 0 or x0 > 0 else self.render_pass
        alpha = clear[3] if len(clear) > 3 else 1.0
        stored = [clear[0], clear[1], clear[2], alpha]
        clear_color = vk.VkClearValue(
            color=vk.VkClearColorValue(float32=encoded_clear(stored) if self.encoded else stored)
        )
        clear_depth = vk.VkClearValue(
            depthStencil=vk.VkClearDepthStencilValue(depth=0.0, stencil=0)
        )
        clears = [clear_color, clear_depth] if self.has_depth else [clear_color]
        area = vk.VkRect2D(
            offset=vk.VkOffset2D(x=x0, y=y0),
            extent=vk.VkExtent2D(width=x1 - x0, height=y1 - y0),
        )
        info = vk.VkRenderPassBeginInfo(
            renderPass=render_pass.handle,
            framebuffer=self.framebuffer.handle,
            renderArea=area,
            pClearValues=clears,
        )
        vk.vkCmdBeginRenderPass(cb, info, vk.VK_SUBPASS_CONTENTS_INLINE)
        if self.encoded:
            self._resolve_next = (*self._resolves[render_pass is self.keep_pass], area)
        viewport = vk.VkViewport(
            x=0.0,
            y=0.0,
            width=float(self.width),
            height=float(self.height),
            minDepth=0.0,
            maxDepth=1.0,
        )
        viewports = [viewport]
        vk.vkCmdSetViewport(cb, 0, 1, viewports)
        scissors = [area]
        vk.vkCmdSetScissor(cb, 0, 1, scissors)

    outputs = 1  # colour attachments

    def end(self, cb: Any) -> None:
        """End the render pass begun on ``cb``, after its draws; an encoded target's
        resolve follows, over the same area."""
        vk.vkCmdEndRenderPass(cb)
        if self._resolve_next is not None:
            resolve, framebuffer, area = self._resolve_next
            self._resolve_next = None
            info = vk.VkRenderPassBeginInfo(
                renderPass=resolve.handle, framebuffer=framebuffer.handle, renderArea=area
            )
            vk.vkCmdBeginRenderPass(cb, info, vk.VK_SUBPASS_CONTENTS_INLINE)
            vk.vkCmdEndRenderPass(cb)

    def finished(self) -> None:
        """The render pass has ended: the single-sample colour is a transfer source (its
        final layout; the pass's dependency made its writes visible to the copy)."""
        sync.after_render_pass(self.color, "transfer-src")

    def pixels(self) -> np.ndarray:
        """The last frame: (height, width, 4) uint8 or float32, row 0 at the top."""
        n = self.width * self.height * 4
        return self.readback.read(self.dtype, n).reshape(self.height, self.width, 4)
