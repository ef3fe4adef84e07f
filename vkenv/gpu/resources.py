"""Buffers, images, views and samplers, each with its own memory, label and `destroy()`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import GpuError
from ..formats import fmt as format_info
from ..formats import image_bytes
from .context import Context
from .formats import (
    BUFFER_USAGES,
    FORMATS,
    IMAGE_USAGES,
    MEMORY_DEVICE_ADDRESS,
    SAMPLE_COUNTS,
    flags,
)
from .vk import LIFECYCLE, call, ffi, vk

HOST = vk.VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | vk.VK_MEMORY_PROPERTY_HOST_COHERENT_BIT
DEVICE = vk.VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT


class Composite:
    """Something made of GPU objects it owns: `destroy()` destroys them newest first and is
    safe to call twice."""

    def __init__(self) -> None:
        self._parts: list[Any] = []

    def _own(self, obj: Any) -> Any:
        self._parts.append(obj)
        return obj

    def destroy(self) -> None:
        for part in reversed(self._parts):
            part.destroy()
        self._parts.clear()


class Handle:
    """A Vulkan object owned by a context: label, handle, `destroy()` safe to call twice."""

    kind = "Handle"

    def __init__(self, ctx: Context, label: str, handle: Any, destroy_fn: Any = None):
        self.ctx, self.label, self.handle = ctx, label, handle
        self._destroy_fn = destroy_fn
        ctx.track(self)

    @property
    def alive(self) -> bool:
        return self.handle is not None

    def _release(self) -> None:
        if self._destroy_fn is not None:
            self._destroy_fn(self.ctx.device, self.handle, None)

    def destroy(self) -> None:
        if self.handle is None:
            return
        with LIFECYCLE:
            self._release()
        self.handle = None
        self.ctx.untrack(self)

    def _describe(self) -> str:
        return ""

    def __repr__(self) -> str:
        extra = self._describe()
        state = "" if self.alive else " destroyed"
        return f"<{self.kind} {self.label!r}{' ' + extra if extra else ''}{state}>"


def _view_type(cube: bool, layers: int) -> int:
    """The view an image is sampled or drawn through: a cube, an array of layers, or 2D."""
    if cube:
        return vk.VK_IMAGE_VIEW_TYPE_CUBE
    return vk.VK_IMAGE_VIEW_TYPE_2D_ARRAY if layers > 1 else vk.VK_IMAGE_VIEW_TYPE_2D


def _image_info(image: Image, usage: tuple[str, ...]) -> Any:
    """The create info of ``image`` (its size, format, layers, levels, samples) with
    ``usage``."""
    flags_ = vk.VK_IMAGE_CREATE_CUBE_COMPATIBLE_BIT if image.cube else 0
    if image.also is not None:  # viewed in a second format too
        flags_ |= vk.VK_IMAGE_CREATE_MUTABLE_FORMAT_BIT
    return vk.VkImageCreateInfo(
        flags=flags_,
        imageType=vk.VK_IMAGE_TYPE_2D,
        format=image.vk_format,
        extent=vk.VkExtent3D(width=image.width, height=image.height, depth=1),
        mipLevels=image.levels,
        arrayLayers=image.layers,
        samples=SAMPLE_COUNTS[image.samples],
        tiling=vk.VK_IMAGE_TILING_OPTIMAL,
        usage=flags(IMAGE_USAGES, usage),
        sharingMode=vk.VK_SHARING_MODE_EXCLUSIVE,
        initialLayout=vk.VK_IMAGE_LAYOUT_UNDEFINED,
    )


def _allocate(ctx: Context, req: Any, want: int, label: str, address: bool = False) -> Any:
    """Memory for ``req``; ``address``: a buffer whose device address is taken."""
    index = ctx.memory_type(req.memoryTypeBits, want, label)
    chain = (
        vk.VkMemoryAllocateFlagsInfo(flags=MEMORY_DEVICE_ADDRESS, deviceMask=0) if address else None
    )
    info = vk.VkMemoryAllocateInfo(allocationSize=req.size, memoryTypeIndex=index, pNext=chain)
    return call(
        f"vkAllocateMemory ({label}, {req.size} bytes)", vk.vkAllocateMemory, ctx.device, info, None
    )


class Buffer(Handle):
    """A buffer with its own memory; ``host=True`` makes it mapped for the CPU for its life."""

    kind = "Buffer"

    def __init__(
        self, ctx: Context, label: str, size: int, usage: tuple[str, ...], host: bool = False
    ):
        if size <= 0:
            raise GpuError(f"buffer {label!r}: size must be positive, got {size}")
        info = vk.VkBufferCreateInfo(
            size=size, usage=flags(BUFFER_USAGES, usage), sharingMode=vk.VK_SHARING_MODE_EXCLUSIVE
        )
        handle = call(f"vkCreateBuffer ({label})", vk.vkCreateBuffer, ctx.device, info, None)
        super().__init__(ctx, label, handle, vk.vkDestroyBuffer)
        self.size, self.host, self.mapped = size, host, None
        self.content_bytes = size
        self.memory = None
        try:
            req = vk.vkGetBufferMemoryRequirements(ctx.device, handle)
            self.memory_size = req.size
            address = "device-address" in usage
            self.memory = _allocate(ctx, req, HOST if host else DEVICE, label, address)
            call("vkBindBufferMemory", vk.vkBindBufferMemory, ctx.device, handle, self.memory, 0)
            if host:
                self.mapped = call(
                    "vkMapMemory", vk.vkMapMemory, ctx.device, self.memory, 0, size, 0
                )
        except BaseException:
            self.destroy()
            raise

    def write(self, data: bytes | np.ndarray, offset: int = 0) -> None:
        raw = data.tobytes() if isinstance(data, np.ndarray) else bytes(data)
        if offset + len(raw) > self.size:
            raise GpuError(
                f"buffer {self.label!r}: write of {len(raw)} bytes at {offset} "
                f"exceeds its {self.size} bytes"
            )
        self.mapped[offset : offset + len(raw)] = raw

    def read(self, dtype: Any, count: int, offset: int = 0) -> np.ndarray:
        """A copy (never a view: the mapping is not the array's owner) of mapped memory."""
        return np.frombuffer(self.mapped, dtype=dtype, count=count, offset=offset).copy()

    def _release(self) -> None:
        if self.mapped is not None:
            vk.vkUnmapMemory(self.ctx.device, self.memory)
            self.mapped = None
        vk.vkDestroyBuffer(self.ctx.device, self.handle, None)
        if self.memory is not None:
            vk.vkFreeMemory(self.ctx.device, self.memory, None)

    def _describe(self) -> str:
        return f"{self.size} bytes{' host' if self.host else ''}"


class Image(Handle):
    """A 2D image (``layers=6, cube=True`` for a cube map) with its memory and a full view;
    with ``also`` (a format of the same texel size) a second full view in that format,
    ``also_view``."""

    kind = "Image"

    def __init__(
        self,
        ctx: Context,
        label: str,
        width: int,
        height: int,
        fmt: str,
        usage: tuple[str, ...],
        *,
        layers: int = 1,
        levels: int = 1,
        cube: bool = False,
        samples: int = 1,
        also: str | None = None,
    ):
        self.width, self.height, self.format, self.also = width, height, fmt, also
        self.layers, self.levels, self.cube, self.samples = layers, levels, cube, samples
        self.usage = tuple(usage)
        self.vk_format = FORMATS[fmt]
        # each level's last use as recorded (`vkenv.gpu.sync`), all its layers alike
        self.uses = ["undefined"] * levels
        # What the plan counts for this image (the driver's allocation adds its padding).
        self.content_bytes = image_bytes(
            width, height, fmt, layers=layers, levels=levels, samples=samples
        )
        self.aspect = (
            vk.VK_IMAGE_ASPECT_DEPTH_BIT if fmt.startswith("d") else vk.VK_IMAGE_ASPECT_COLOR_BIT
        )
        info = _image_info(self, usage)
        handle = call(
            f"vkCreateImage ({label} {width}x{height}x{layers} {fmt})",
            vk.vkCreateImage,
            ctx.device,
            info,
            None,
        )
        super().__init__(ctx, label, handle)
        self.memory = self.view = self.also_view = None
        try:
            req = vk.vkGetImageMemoryRequirements(ctx.device, handle)
            self.memory_size = req.size
            self.memory = _allocate(ctx, req, DEVICE, label)
            call("vkBindImageMemory", vk.vkBindImageMemory, ctx.device, handle, self.memory, 0)
            self.view = self.make_view(_view_type(cube, layers))
            if also is not None:
                self.also_view = self.make_view(_view_type(cube, layers), fmt=also)
        except BaseException:
            self.destroy()
            raise

    def subresource(
        self, level: int = 0, levels: int | None = None, layer: int = 0, layers: int | None = None
    ) -> Any:
        return vk.VkImageSubresourceRange(
            aspectMask=self.aspect,
            baseMipLevel=level,
            levelCount=self.levels - level if levels is None else levels,
            baseArrayLayer=layer,
            layerCount=self.layers - layer if layers is None else layers,
        )

    def make_view(
        self, view_type: int, level: int = 0, levels: int | None = None, fmt: str | None = None
    ) -> Any:
        """A raw view handle (in the image's format, or ``fmt``); the image destroys the
        views it made."""
        info = vk.VkImageViewCreateInfo(
            image=self.handle,
            viewType=view_type,
            format=self.vk_format if fmt is None else FORMATS[fmt],
            subresourceRange=self.subresource(level, levels),
        )
        view = call(
            f"vkCreateImageView ({self.label})", vk.vkCreateImageView, self.ctx.device, info, None
        )
        self._views = [*getattr(self, "_views", []), view]
        return view

    @property
    def texel_bytes(self) -> int:
        return format_info(self.format).texel_bytes

    def _release(self) -> None:
        dev = self.ctx.device
        for view in getattr(self, "_views", []):
            vk.vkDestroyImageView(dev, view, None)
        self._views = []
        vk.vkDestroyImage(dev, self.handle, None)
        if self.memory is not None:
            vk.vkFreeMemory(dev, self.memory, None)

    def _describe(self) -> str:
        kind = f"{self.width}x{self.height}x{self.layers}"
        ms = f" samples={self.samples}" if self.samples > 1 else ""
        return f"{kind} {self.format} mips={self.levels}{ms}"


class Sampler(Handle):
    """Trilinear sampler; ``seamless=False`` turns off filtering across cube faces
    (``VK_EXT_non_seamless_cube_map``), ``repeat_u`` wraps u for equirect images,
    ``repeat`` u and v (a glTF texture's default); ``nearest``: no filtering (images read
    texel by texel, of formats that may not filter)."""

    kind = "Sampler"

    def __init__(
        self,
        ctx: Context,
        label: str,
        *,
        max_lod: float,
        seamless: bool = True,
        repeat_u: bool = False,
        repeat: bool = False,
        nearest: bool = False,
    ):
        flags_ = 0
        if not seamless:
            if not ctx.non_seamless_cube_map:
                raise GpuError(
                    f"device {ctx.info.name} has no VK_EXT_non_seamless_cube_map: "
                    "non-seamless cube filtering cannot be shown on it"
                )
            flags_ = vk.VK_SAMPLER_CREATE_NON_SEAMLESS_CUBE_MAP_BIT_EXT
        clamp = vk.VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE
        mip_nearest = vk.VK_SAMPLER_MIPMAP_MODE_NEAREST
        info = vk.VkSamplerCreateInfo(
            flags=flags_,
            magFilter=vk.VK_FILTER_NEAREST if nearest else vk.VK_FILTER_LINEAR,
            minFilter=vk.VK_FILTER_NEAREST if nearest else vk.VK_FILTER_LINEAR,
            mipmapMode=mip_nearest if nearest else vk.VK_SAMPLER_MIPMAP_MODE_LINEAR,
            addressModeU=vk.VK_SAMPLER_ADDRESS_MODE_REPEAT if repeat_u or repeat else clamp,
            addressModeV=vk.VK_SAMPLER_ADDRESS_MODE_REPEAT if repeat else clamp,
            addressModeW=clamp,
            minLod=0.0,
            maxLod=float(max_lod),
            borderColor=vk.VK_BORDER_COLOR_FLOAT_OPAQUE_BLACK,
        )
        handle = call(f"vkCreateSampler ({label})", vk.vkCreateSampler, ctx.device, info, None)
        super().__init__(ctx, label, handle, vk.vkDestroySampler)
        self.seamless, self.max_lod = seamless, max_lod

    def _describe(self) -> str:
        return f"{'seamless' if self.seamless else 'non-seamless'} maxLod={self.max_lod:g}"


def host_bytes(data: np.ndarray | bytes) -> Any:
    """cffi data over ``data`` for ``void*`` arguments (push constants)."""
    raw = data.tobytes() if isinstance(data, np.ndarray) else data
    return ffi.from_buffer(raw)
