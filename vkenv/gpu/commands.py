"""Recording helpers: uploads, readbacks and command buffers recorded once (their barriers
and layouts are `vkenv.gpu.sync`'s, from the uses they name)."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import sync
from .context import Context
from .resources import Buffer, Handle, Image
from .vk import call, vk


def upload_layers(ctx: Context, image: Image, pixels: np.ndarray, final: str) -> None:
    """Copy ``pixels`` (layers, H, W, texel) into level 0 of every layer of ``image``,
    then leave level 0 in use ``final`` (`vkenv.gpu.sync`: "transfer-dst" for a mip chain
    to be blitted from it, "sampled"; the other levels stay as they were)."""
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
            sync.use(cb, image, "transfer-dst", 0, 1, discard=True)
            dst = sync.layout("transfer-dst")
            vk.vkCmdCopyBufferToImage(cb, staging.handle, image.handle, dst, 1, regions)
            if final != "transfer-dst":
                sync.use(cb, image, final, 0, 1)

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


def copy_image_to_buffer(
    cb: Any, image: Image, buffer: Buffer, level: int = 0, layer: int = 0, layers: int = 1
) -> None:
    """Record a copy of one level (tightly packed rows, layer after layer) into ``buffer``,
    with the barrier that makes it visible to the host after the fence; the level is used
    as a transfer source from here (`vkenv.gpu.sync`)."""
    sync.use(cb, image, "transfer-src", level, 1)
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
    src = sync.layout("transfer-src")
    vk.vkCmdCopyImageToBuffer(cb, image.handle, src, buffer.handle, 1, regions)
    sync.buffer(cb, buffer, "transfer-write", "host-read")


def read_level(ctx: Context, image: Image, level: int, dtype: Any) -> np.ndarray:
    """Read one mip level of all layers back: (layers, h, w, channels) of ``dtype``; the
    level is used as it was before once copied."""
    w, h = max(1, image.width >> level), max(1, image.height >> level)
    nbytes = w * h * image.layers * image.texel_bytes
    buf = Buffer(ctx, f"{image.label}-readback", nbytes, ("transfer-dst",), host=True)
    try:
        was = image.uses[level]

        def record(cb: Any) -> None:
            copy_image_to_buffer(cb, image, buf, level, 0, image.layers)
            if was != "undefined":
                sync.use(cb, image, was, level, 1)

        ctx.submit(f"read back {image.label} level {level}", record)
        itemsize = np.dtype(dtype).itemsize
        out = buf.read(dtype, nbytes // itemsize)
    finally:
        buf.destroy()
    return out.reshape(image.layers, h, w, -1)


class RecordedCommands(Handle):
    """A command buffer recorded once and submitted many times (a renderer's frame):
    only the uniforms it reads change between submissions. It must leave every image it
    touches in the use it found it in (`vkenv.gpu.sync.recording`); with ``closed`` False
    it is one of several submitted in order that do so together (the caller checks)."""

    kind = "RecordedCommands"

    def __init__(self, ctx: Context, label: str, record: Any, closed: bool = True):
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
                if closed:  # submitted many times: it leaves its images as it found them
                    with sync.recording(label):
                        record(cb)
                else:  # one of several submitted in order (closed together: the caller's)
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
