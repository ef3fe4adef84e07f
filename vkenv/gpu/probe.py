"""Dynamic cube maps (probes): the scene seen from a point, six faces rendered into a cube
image with its mip chain, so that an object can reflect the others (the lecture's "each
object has its own environment map").

Each face is drawn into a square scratch target with an ordinary camera at the probe's
centre looking along the face's axis, then copied into the cube's face mirrored left to
right: a cube face seen from inside is the mirror image of what a camera sees (its s axis
runs against the camera's right, docs/conventions.md), and mirroring in the copy keeps
every triangle's winding, culling and gl_FrontFacing as in any other pass.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..cubemap import face_st_to_direction, mip_levels
from ..formats import PROBE_FORMAT
from .commands import SHADER_READ, TRANSFER_DST, transition
from .context import Context
from .cube import record_mip_chain
from .resources import Composite, Image, Sampler
from .vk import vk


def face_camera(face: int) -> tuple[np.ndarray, np.ndarray]:
    """(forward, up) of the camera that sees cube face ``face`` mirrored: forward through
    the face's centre, up against the face's t axis (t grows down the face's rows)."""
    c = face_st_to_direction(face, np.array(0.5), np.array(0.5))
    t = face_st_to_direction(face, np.array(0.5), np.array(1.0)) - c
    return c / np.linalg.norm(c), -t / np.linalg.norm(t)


class ProbeCube(Composite):
    """A cube image of ``size``² faces with its full mip chain, written face by face from
    a scratch `RenderTarget` (`record_face`), then filtered (`record_chain`)."""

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
        except BaseException:
            self.destroy()
            raise

    @property
    def view(self) -> Any:
        return self.image.view

    def record_start(self, cb: Any) -> None:
        """Level 0 ready to be written (what it held is discarded, once every read of it
        by the passes before has ended)."""
        undefined = vk.VK_IMAGE_LAYOUT_UNDEFINED
        transition(cb, self.image, undefined, TRANSFER_DST, 0, 1, after=SHADER_READ)

    def record_face(self, cb: Any, scratch: Any, face: int) -> None:
        """Copy the scratch target's colour (in TRANSFER_SRC, as its render pass leaves
        it) into ``face`` of level 0, mirrored left to right."""
        n = self.size
        blit = vk.VkImageBlit(
            srcSubresource=vk.VkImageSubresourceLayers(
                aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT, mipLevel=0, baseArrayLayer=0, layerCount=1
            ),
            srcOffsets=[vk.VkOffset3D(x=0, y=0, z=0), vk.VkOffset3D(x=n, y=n, z=1)],
            dstSubresource=vk.VkImageSubresourceLayers(
                aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT,
                mipLevel=0,
                baseArrayLayer=face,
                layerCount=1,
            ),
            dstOffsets=[vk.VkOffset3D(x=n, y=0, z=0), vk.VkOffset3D(x=0, y=n, z=1)],
        )
        blits = [blit]
        vk.vkCmdBlitImage(
            cb,
            scratch.color.handle,
            vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
            self.image.handle,
            vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
            1,
            blits,
            vk.VK_FILTER_NEAREST,
        )

    def record_chain(self, cb: Any) -> None:
        """The mip chain by blits, then every level ready to be sampled."""
        record_mip_chain(cb, self.image, after=SHADER_READ)

    def read_level(self, level: int) -> Any:
        from .commands import read_level

        return read_level(self.ctx, self.image, level, SHADER_READ, np.float16)

    def __repr__(self) -> str:
        return f"<ProbeCube {self.label!r} {self.size}x{self.size}x6 {PROBE_FORMAT}>"
