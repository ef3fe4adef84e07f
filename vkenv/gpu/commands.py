"""Recording helpers: image layout transitions with their barriers, uploads and readbacks."""

from __future__ import annotations

from typing import Any

import numpy as np

from .context import Context
from .resources import Buffer, Handle, Image
from .vk import call, vk

# What each layout is used for: (access mask, pipeline stage) on either side of a barrier.
_LAYOUT_USE = {
    vk.VK_IMAGE_LAYOUT_UNDEFINED: (0, vk.VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT),
    vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL: (
        vk.VK_ACCESS_TRANSFER_WRITE_BIT,
        vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
    ),
    vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL: (
        vk.VK_ACCESS_TRANSFER_READ_BIT,
        vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
    ),
    vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL: (
        vk.VK_ACCESS_SHADER_READ_BIT,
        vk.VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT | vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
    ),
    vk.VK_IMAGE_LAYOUT_GENERAL: (
        vk.VK_ACCESS_SHADER_WRITE_BIT | vk.VK_ACCESS_SHADER_READ_BIT,
        vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
    ),
}

SHADER_READ = vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL
TRANSFER_DST = vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL
TRANSFER_SRC = vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL
GENERAL = vk.VK_IMAGE_LAYOUT_GENERAL
UNDEFINED = vk.VK_IMAGE_LAYOUT_UNDEFINED


def transition(
    cb: Any,
    image: Image,
    old: int,
    new: int,
    level: int = 0,
    levels: int | None = None,
    after: int | None = None,
) -> None:
    """Move mip levels of ``image`` from layout ``old`` to ``new``; the barrier waits for
    the accesses that ``old`` implies (or, ``after``, those of that layout: an image
    discarded, UNDEFINED, once the reads of its last contents are done) and blocks those
    that ``new`` implies."""
    src_access, src_stage = _LAYOUT_USE[old if after is None else after]
    dst_access, dst_stage = _LAYOUT_USE[new]
    barrier = vk.VkImageMemoryBarrier(
        srcAccessMask=src_access,
        dstAccessMask=dst_access,
        oldLayout=old,
        newLayout=new,
        srcQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
        dstQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
        image=image.handle,
        subresourceRange=image.subresource(level, levels),
    )
    barriers = [barrier]
    vk.vkCmdPipelineBarrier(cb, src_stage, dst_stage, 0, 0, None, 0, None, 1, barriers)


def upload_layers(ctx: Context, image: Image, pixels: np.ndarray, final: int) -> None:
    """Copy ``pixels`` (layers, H, W, texel) into level 0 of every layer of ``image``,
    then leave level 0 in layout ``final`` (the other levels stay undefined)."""
    data = np.ascontiguousarray(pixels)
    staging = Buffer(ctx, f"{image.label}-staging", data.nbytes, ("transfer-src",), host=True)
    try:
        staging.write(data)
        region = vk.VkBufferImageCopy(
            bufferOffset=0,
            bufferRowLength=0,
            bufferImageHeight=0,
            imageSubresource=vk.VkImageSubresourceLayers(
                aspectMask=image.aspect, mipLevel=0, baseArrayLayer=0, layerCount=image.layers
            ),
            imageOffset=vk.VkOffset3D(x=0, y=0, z=0),
            imageExtent=vk.VkExtent3D(width=image.width, height=image.height, depth=1),
        )
        regions = [region]

        def record(cb: Any) -> None:
            transition(cb, image, UNDEFINED, TRANSFER_DST, 0, 1)
            vk.vkCmdCopyBufferToImage(cb, staging.handle, image.handle, TRANSFER_DST, 1, regions)
            transition(cb, image, TRANSFER_DST, final, 0, 1)

        ctx.submit(f"upload {image.label}", record)
    finally:
        staging.destroy()


def upload_buffer(ctx: Context, label: str, data: bytes, usage: tuple[str, ...]) -> Buffer:
    """A device-local buffer holding ``data``, filled through a staging copy."""
    buf = Buffer(ctx, label, len(data), (*usage, "transfer-dst"))
    staging = Buffer(ctx, f"{label}-staging", len(data), ("transfer-src",), host=True)
    try:
        staging.write(data)
        region = vk.VkBufferCopy(srcOffset=0, dstOffset=0, size=len(data))
        regions = [region]
        ctx.submit(
            f"upload {label}",
            lambda cb: vk.vkCmdCopyBuffer(cb, staging.handle, buf.handle, 1, regions),
        )
    except BaseException:
        buf.destroy()
        raise
    finally:
        staging.destroy()
    return buf


def host_read_barrier(cb: Any, buffer: Buffer, stage: int, access: int) -> None:
    """Make writes to ``buffer`` by ``stage`` visible to the host once the fence signals."""
    barrier = vk.VkBufferMemoryBarrier(
        srcAccessMask=access,
        dstAccessMask=vk.VK_ACCESS_HOST_READ_BIT,
        srcQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
        dstQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
        buffer=buffer.handle,
        offset=0,
        size=buffer.size,
    )
    barriers = [barrier]
    vk.vkCmdPipelineBarrier(
        cb, stage, vk.VK_PIPELINE_STAGE_HOST_BIT, 0, 0, None, 1, barriers, 0, None
    )


def copy_image_to_buffer(
    cb: Any, image: Image, buffer: Buffer, level: int = 0, layer: int = 0, layers: int = 1
) -> None:
    """Record a copy of one level (tightly packed rows, layer after layer) into ``buffer``,
    with the barrier that makes it visible to the host after the fence."""
    w, h = max(1, image.width >> level), max(1, image.height >> level)
    region = vk.VkBufferImageCopy(
        bufferOffset=0,
        bufferRowLength=0,
        bufferImageHeight=0,
        imageSubresource=vk.VkImageSubresourceLayers(
            aspectMask=image.aspect, mipLevel=level, baseArrayLayer=layer, layerCount=layers
        ),
        imageOffset=vk.VkOffset3D(x=0, y=0, z=0),
        imageExtent=vk.VkExtent3D(width=w, height=h, depth=1),
    )
    regions = [region]
    vk.vkCmdCopyImageToBuffer(cb, image.handle, TRANSFER_SRC, buffer.handle, 1, regions)
    host_read_barrier(
        cb, buffer, vk.VK_PIPELINE_STAGE_TRANSFER_BIT, vk.VK_ACCESS_TRANSFER_WRITE_BIT
    )


def read_level(ctx: Context, image: Image, level: int, layout: int, dtype: Any) -> np.ndarray:
    """Read one mip level of all layers back: (layers, h, w, channels) of ``dtype``.

    ``layout`` is the level's current layout; it is restored after the copy.
    """
    w, h = max(1, image.width >> level), max(1, image.height >> level)
    nbytes = w * h * image.layers * image.texel_bytes
    buf = Buffer(ctx, f"{image.label}-readback", nbytes, ("transfer-dst",), host=True)
    try:

        def record(cb: Any) -> None:
            transition(cb, image, layout, TRANSFER_SRC, level, 1)
            copy_image_to_buffer(cb, image, buf, level, 0, image.layers)
            transition(cb, image, TRANSFER_SRC, layout, level, 1)

        ctx.submit(f"read back {image.label} level {level}", record)
        itemsize = np.dtype(dtype).itemsize
        out = buf.read(dtype, nbytes // itemsize)
    finally:
        buf.destroy()
    return out.reshape(image.layers, h, w, -1)


class RecordedCommands(Handle):
    """A command buffer recorded once and submitted many times (a renderer's frame):
    only the uniforms it reads change between submissions."""

    kind = "RecordedCommands"

    def __init__(self, ctx: Context, label: str, record: Any):
        alloc = vk.VkCommandBufferAllocateInfo(
            commandPool=ctx.command_pool,
            level=vk.VK_COMMAND_BUFFER_LEVEL_PRIMARY,
            commandBufferCount=1,
        )
        with ctx.exclusive():  # the pool is the context's, shared by threads
            cb = call(
                f"vkAllocateCommandBuffers ({label})",
                vk.vkAllocateCommandBuffers,
                ctx.device,
                alloc,
            )[0]
            super().__init__(ctx, label, cb)
            try:
                call(
                    f"vkBeginCommandBuffer ({label})",
                    vk.vkBeginCommandBuffer,
                    cb,
                    vk.VkCommandBufferBeginInfo(),
                )
                record(cb)
                call(f"vkEndCommandBuffer ({label})", vk.vkEndCommandBuffer, cb)
            except BaseException:
                self.destroy()
                raise

    def submit(self) -> None:
        """Run the commands and wait for them to finish."""
        self.ctx.submit_recorded(self.label, self.handle)

    def _release(self) -> None:
        handles = [self.handle]
        with self.ctx.exclusive():
            vk.vkFreeCommandBuffers(self.ctx.device, self.ctx.command_pool, 1, handles)
