"""Formats, usages and sample counts by name, mapped to their `VK_*` values. The formats
themselves are `vkenv.formats.FORMATS`; this module only resolves their ``vk`` names."""

from __future__ import annotations

from .. import formats as _registry
from .vk import vk

FORMATS = {name: getattr(vk, f.vk) for name, f in _registry.FORMATS.items()}

IMAGE_USAGES = {
    "sampled": vk.VK_IMAGE_USAGE_SAMPLED_BIT,
    "storage": vk.VK_IMAGE_USAGE_STORAGE_BIT,
    "transfer-src": vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
    "transfer-dst": vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT,
    "color": vk.VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT,
    "depth": vk.VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT,
    "transient": vk.VK_IMAGE_USAGE_TRANSIENT_ATTACHMENT_BIT,
}

BUFFER_USAGES = {
    "vertex": vk.VK_BUFFER_USAGE_VERTEX_BUFFER_BIT,
    "index": vk.VK_BUFFER_USAGE_INDEX_BUFFER_BIT,
    "uniform": vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
    "storage": vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
    "transfer-src": vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
    "transfer-dst": vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT,
    # ray queries (VK_KHR_acceleration_structure); the bindings lack the core address bit
    "device-address": 0x20000,  # VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT
    "accel-input": vk.VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR,
    "accel-storage": vk.VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_STORAGE_BIT_KHR,
}
# VkMemoryAllocateFlagsInfo's VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT (missing from the
# bindings): memory of a buffer whose device address is taken
MEMORY_DEVICE_ADDRESS = 0x2

SAMPLE_COUNTS = {
    1: vk.VK_SAMPLE_COUNT_1_BIT,
    2: vk.VK_SAMPLE_COUNT_2_BIT,
    4: vk.VK_SAMPLE_COUNT_4_BIT,
    8: vk.VK_SAMPLE_COUNT_8_BIT,
}


def flags(table: dict[str, int], names: tuple[str, ...] | list[str]) -> int:
    """OR of the named bits of ``table``; an unknown name is a programming error."""
    out = 0
    for n in names:
        out |= table[n]
    return out
