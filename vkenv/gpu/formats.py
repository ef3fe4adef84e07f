"""Formats, usages and sample counts by name, mapped to their `VK_*` values in one table."""

from __future__ import annotations

from .vk import vk

FORMATS = {
    "rgba8": vk.VK_FORMAT_R8G8B8A8_UNORM,
    "rgba8-srgb": vk.VK_FORMAT_R8G8B8A8_SRGB,
    "rgba16f": vk.VK_FORMAT_R16G16B16A16_SFLOAT,
    "rgba32f": vk.VK_FORMAT_R32G32B32A32_SFLOAT,
    "d32f": vk.VK_FORMAT_D32_SFLOAT,
}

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
}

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
