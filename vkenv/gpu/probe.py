"""Dynamic cube maps (probes): the scene seen from a point, six faces rendered into a cube
image with its mip chain, so that an object can reflect the others (the lecture's "each
object has its own environment map").

All six faces are drawn in one render pass into a six-layer scratch target, each draw
instanced six times: the shaders' `.layered` variants send instance f to layer f and draw
it with an ordinary 90° camera at the probe's centre looking along face f's axis. The six
layers are then copied into the cube's faces in one blit, mirrored left to right: a cube
face seen from inside is the mirror image of what a camera sees (its s axis runs against
the camera's right, docs/conventions.md), and mirroring in the copy keeps every
triangle's winding, culling and gl_FrontFacing as in any other pass.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..formats import PROBE_FORMAT, mip_levels
from . import sync
from .context import Context
from .cube import record_mip_chain
from .resources import Composite, Image, Sampler
from .vk import vk


class ProbeCube(Composite):
    """A cube image of ``size``² faces with its full mip chain, written from a six-layer
    scratch `RenderTarget` and filtered (`record_update`)."""

    def __init__(self, ctx: Context, size: int, label: str = "probe"):
        self.ctx, self.label, self.size = ctx, label, size
        self.levels = mip_levels(size)
        super().__init__()
        try:
            self.image = self._own(
                Image(
                    ctx,
                    label,
                    size,
                    size,
                    PROBE_FORMAT,
                    ("sampled", "transfer-src", "transfer-dst"),
                    layers=6,
                    levels=self.levels,
                    cube=True,
                )
            )
            self.sampler = self._own(
                Sampler(ctx, f"{label}-sampler", max_lod=float(self.levels - 1))
            )
            # sampled between frames: every recorded frame finds it so and leaves it so
            ctx.submit(f"{label} ready", lambda cb: sync.use(cb, self.image, "sampled"))
        except BaseException:
            self.destroy()
            raise

    @property
    def view(self) -> Any:
        return self.image.view

    def record_update(self, cb: Any, scratch: Any) -> None:
        """Copy the scratch target's six layers (a transfer source, as its render pass
        leaves them) into the faces of level 0, mirrored left to right, once every read of
        the map by the passes before has ended; then the mip chain by blits, and every
        level ready to be sampled."""
        sync.use(cb, scratch.color, "transfer-src")
        sync.use(cb, self.image, "transfer-dst", 0, 1, discard=True)
        n = self.size

        def layers() -> Any:
            return vk.VkImageSubresourceLayers(
                aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT, mipLevel=0, baseArrayLayer=0, layerCount=6
            )

        blit = vk.VkImageBlit(
            srcSubresource=layers(),
            srcOffsets=[vk.VkOffset3D(x=0, y=0, z=0), vk.VkOffset3D(x=n, y=n, z=1)],
            dstSubresource=layers(),
            dstOffsets=[vk.VkOffset3D(x=n, y=0, z=0), vk.VkOffset3D(x=0, y=n, z=1)],
        )
        blits = [blit]
        vk.vkCmdBlitImage(
            cb,
            scratch.color.handle,
            sync.layout("transfer-src"),
            self.image.handle,
            sync.layout("transfer-dst"),
            1,
            blits,
            vk.VK_FILTER_NEAREST,
        )
        record_mip_chain(cb, self.image)

    def read_level(self, level: int) -> Any:
        from .commands import read_level

        return read_level(self.ctx, self.image, level, np.float16)

    def __repr__(self) -> str:
        return f"<ProbeCube {self.label!r} {self.size}x{self.size}x6 {PROBE_FORMAT}>"
