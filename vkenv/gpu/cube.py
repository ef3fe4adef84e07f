"""The environment cube map on the GPU: upload of six faces, or conversion of an
equirect image by a compute shader, then the mip chain by `vkCmdBlitImage`, level by level.

It receives a prepared `HostEnvironment` (sanitised data, final formats and size) and
decides nothing about them."""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np

from ..envdata import CubeFaces, Equirect, HostEnvironment
from ..errors import GpuError
from ..formats import cube_bytes, fmt, mip_levels
from . import sync
from .commands import upload_layers
from .compute import ComputeProgram
from .context import Context
from .resources import Composite, Image, Sampler
from .vk import vk

# Equirect conversion: set 0 binding 0 the equirect sampler, binding 1 the cube as a
# storage 2D array; push constant: face size (int). Mirrors shaders/glsl/equirect_to_cube.comp.
EQUIRECT_BINDINGS = ((0, "sampler", ("comp",)), (1, "storage-image", ("comp",)))
EQUIRECT_PUSH_BYTES = 4
EQUIRECT_GROUP = 8


def record_mip_chain(cb: Any, image: Image) -> None:
    """Fill levels 1.. of every layer (a cube's six faces; a texture's one, of any
    aspect) by blitting each level from the one above, and leave every level sampled.

    Expects level 0 just written as a transfer destination (an upload, a copy); the old
    contents of levels 1.. are discarded once their last use has ended (an image made
    again every frame: `vkenv.gpu.sync`).
    """
    if image.levels > 1:
        sync.use(cb, image, "transfer-dst", 1, image.levels - 1, discard=True)
    src, dst = sync.layout("transfer-src"), sync.layout("transfer-dst")
    for level in range(1, image.levels):
        # The source level was just written (upload or previous blit): make it readable.
        sync.use(cb, image, "transfer-src", level - 1, 1)
        sw, dw = max(1, image.width >> (level - 1)), max(1, image.width >> level)
        sh, dh = max(1, image.height >> (level - 1)), max(1, image.height >> level)
        blit = vk.VkImageBlit(
            srcSubresource=vk.VkImageSubresourceLayers(
                aspectMask=image.aspect,
                mipLevel=level - 1,
                baseArrayLayer=0,
                layerCount=image.layers,
            ),
            srcOffsets=[vk.VkOffset3D(x=0, y=0, z=0), vk.VkOffset3D(x=sw, y=sh, z=1)],
            dstSubresource=vk.VkImageSubresourceLayers(
                aspectMask=image.aspect, mipLevel=level, baseArrayLayer=0, layerCount=image.layers
            ),
            dstOffsets=[vk.VkOffset3D(x=0, y=0, z=0), vk.VkOffset3D(x=dw, y=dh, z=1)],
        )
        blits = [blit]
        vk.vkCmdBlitImage(cb, image.handle, src, image.handle, dst, 1, blits, vk.VK_FILTER_LINEAR)
        sync.use(cb, image, "sampled", level - 1, 1)
    sync.use(cb, image, "sampled", image.levels - 1, 1)


class CubeMap(Composite):
    """A sampled cube image with its full mip chain and a trilinear sampler.

    Parameters
    ----------
    env : the prepared environment: six faces, or an equirect image converted on the GPU
        to ``env.size``-sized faces, in ``env.format``.
    seamless : filter across face edges (Vulkan's default); False needs the device's
        ``VK_EXT_non_seamless_cube_map``.
    levels : levels of the final cube (default: the full chain).
    base_level : levels at the top of the source's chain to drop (the plan's smaller cube).
    into : the final cube's image, made by the caller (the frame graph, from the plan's
        description: ``env.size >> base_level`` square, ``levels`` levels, six layers,
        ``env.format``; usage sampled, transfer-src and -dst, storage for an equirect
        source), which it keeps owning; None: the cube makes its own.
    """

    def __init__(
        self,
        ctx: Context,
        env: HostEnvironment,
        *,
        seamless: bool = True,
        label: str = "env-cube",
        levels: int | None = None,
        base_level: int = 0,
        into: Image | None = None,
    ):
        self.ctx, self.label = ctx, label
        self._into = into
        super().__init__()
        source = env.data
        self.size, self.format = env.size, env.format
        self._check_fits(ctx)
        self.full_levels = mip_levels(self.size)
        # Generate down to the last level wanted of the final (possibly smaller) cube.
        self.levels = min(self.full_levels, (levels or self.full_levels) + base_level)
        if into is not None:
            final = (max(1, self.size >> base_level), self.levels - base_level, 6, self.format)
            got = (into.width, into.levels, into.layers, into.format)
            if got != final or into.height != into.width:
                raise ValueError(f"{label}: the image given is {got}; the cube is {final}")
        try:
            if isinstance(source, CubeFaces):
                self._from_faces(source)
            else:
                self._from_equirect(source, env.input_format)
            if base_level:
                self._drop_top_levels(base_level)
            self.sampler = self._own(
                Sampler(ctx, f"{label}-sampler", max_lod=self.levels - 1, seamless=seamless)
            )
        except BaseException:
            self.destroy()
            raise

    def _drop_top_levels(self, base: int) -> None:
        """Keep levels ``base``.. of the chain as a cube of their own (a plan that knows
        the screen cannot show the finer levels)."""
        old = self.image
        size, levels = max(1, self.size >> base), self.levels - base
        new = self._into or Image(
            self.ctx,
            self.label,
            size,
            size,
            self.format,
            ("sampled", "transfer-src", "transfer-dst"),
            layers=6,
            levels=levels,
            cube=True,
        )
        regions = [
            vk.VkImageCopy(
                srcSubresource=vk.VkImageSubresourceLayers(
                    aspectMask=old.aspect, mipLevel=base + lv, baseArrayLayer=0, layerCount=6
                ),
                srcOffset=vk.VkOffset3D(x=0, y=0, z=0),
                dstSubresource=vk.VkImageSubresourceLayers(
                    aspectMask=old.aspect, mipLevel=lv, baseArrayLayer=0, layerCount=6
                ),
                dstOffset=vk.VkOffset3D(x=0, y=0, z=0),
                extent=vk.VkExtent3D(width=max(1, size >> lv), height=max(1, size >> lv), depth=1),
            )
            for lv in range(levels)
        ]

        def record(cb: Any) -> None:
            sync.use(cb, old, "transfer-src")
            sync.use(cb, new, "transfer-dst", discard=True)
            src, dst = sync.layout("transfer-src"), sync.layout("transfer-dst")
            vk.vkCmdCopyImage(cb, old.handle, src, new.handle, dst, len(regions), regions)
            sync.use(cb, new, "sampled")

        try:
            self.ctx.submit(f"keep levels {base}.. of {self.label}", record)
        except BaseException:
            if new is not self._into:
                new.destroy()
            raise
        self._parts.remove(old)
        old.destroy()
        self.image = new if new is self._into else self._own(new)
        self.size, self.levels, self.full_levels = size, levels, mip_levels(size)

    def _chain(self, usage: tuple[str, ...]) -> Image:
        """The image the chain is made in: the one given, where no level is dropped (it is
        the final cube), else the cube's own."""
        if self._into is not None and self.levels == self._into.levels:
            return self._into
        return self._own(
            Image(self.ctx, self.label, self.size, self.size, self.format, usage,
                  layers=6, levels=self.levels, cube=True)
        )  # fmt: skip

    def _check_fits(self, ctx: Context) -> None:
        """Refuse, before any allocation, a cube the device cannot hold."""
        limit = ctx.limits.maxImageDimensionCube
        if self.size > limit:
            raise GpuError(f"cube size {self.size} exceeds the device's limit of {limit}")
        from ..budget import device_budget

        need = cube_bytes(self.size, self.format)
        heap = ctx.largest_heap()
        allowed, source = device_budget(heap)
        if need > allowed:
            raise GpuError(
                f"a {self.size}x{self.size} {self.format} cube with its mip chain "
                f"needs {need / 2**20:.0f} MiB; the device's largest memory heap "
                f"is {heap / 2**20:.0f} MiB (vkenv uses at most "
                f"{source}): use a smaller environment.size"
            )

    def _from_faces(self, src: CubeFaces) -> None:
        faces = src.faces.astype(fmt(self.format).dtype, copy=False)
        self.image = self._chain(("sampled", "transfer-src", "transfer-dst"))
        upload_layers(self.ctx, self.image, faces, "transfer-dst")
        self.ctx.submit(f"mip chain of {self.label}", lambda cb: record_mip_chain(cb, self.image))

    def _from_equirect(self, src: Equirect, in_fmt: str) -> None:
        ctx = self.ctx
        h, w = src.image.shape[:2]
        if w > ctx.limits.maxImageDimension2D:
            raise GpuError(
                f"equirect width {w} exceeds the device's 2D limit {ctx.limits.maxImageDimension2D}"
            )
        pixels = src.image.astype(np.float32) if src.hdr else src.image
        parts: list[Any] = []
        try:
            eq = Image(ctx, "equirect", w, h, in_fmt, ("sampled", "transfer-dst"))
            parts.append(eq)
            upload_layers(ctx, eq, pixels[None], "sampled")
            self.image = self._chain(("sampled", "storage", "transfer-src", "transfer-dst"))
            storage_view = self.image.make_view(vk.VK_IMAGE_VIEW_TYPE_2D_ARRAY, 0, 1)
            sampler = Sampler(ctx, "equirect-sampler", max_lod=0.0, repeat_u=True)
            parts.append(sampler)
            shader = (
                "equirect_to_cube_f32.comp" if self.format == "rgba32f" else "equirect_to_cube.comp"
            )
            program = ComputeProgram(ctx, shader, EQUIRECT_BINDINGS, EQUIRECT_PUSH_BYTES)
            parts.append(program)
            dset = program.descriptor_set("equirect-descriptors")
            dset.write_image(0, eq.view, sampler)
            dset.write_image(1, storage_view, None, sync.layout("storage-write"))
            groups = math.ceil(self.size / EQUIRECT_GROUP)

            def record(cb: Any) -> None:
                sync.use(cb, self.image, "storage-write", 0, 1, discard=True)
                program.record(cb, dset, struct.pack("<i", self.size), (groups, groups, 6))
                # the compute writes to level 0 land before the first blit reads it
                sync.use(cb, self.image, "transfer-dst", 0, 1)
                record_mip_chain(cb, self.image)

            ctx.submit(f"equirect to cube {self.label}", record)
        finally:
            for p in reversed(parts):
                p.destroy()

    @property
    def view(self) -> Any:
        return self.image.view

    def read_level(self, level: int) -> np.ndarray:
        """Level ``level`` of all faces as linear-or-stored values: (6, n, n, 4)."""
        from .commands import read_level

        return read_level(self.ctx, self.image, level, fmt(self.format).dtype)

    def __repr__(self) -> str:
        return (
            f"<CubeMap {self.label!r} {self.size}x{self.size}x6 {self.format} mips={self.levels}>"
        )
