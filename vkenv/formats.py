"""Image formats by name: the one table of texel sizes, numpy dtypes, colour encodings and
API formats, and the one place where a cube's format is chosen.

Pure Python: the Vulkan layer maps ``vk`` names to constants (`vkenv.gpu.formats`), the
OpenGL backend reads ``gl``; the plan sizes memory with `image_bytes`, the same function
the GPU layer's images report their size with.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The largest finite half float: HDR data above it need a full-float cube.
HALF_MAX = 65504.0


@dataclass(frozen=True)
class ImageFormat:
    """One texel format.

    name : vkenv's name (``rgba16f``), used everywhere else.
    texel_bytes : bytes per texel (per sample).
    dtype : numpy dtype of one channel as uploaded and read back.
    float : channels are floating point (linear, unclamped).
    srgb : 8-bit channels are sRGB-encoded and decoded to linear when sampled.
    vk : the `VkFormat` constant's name.
    gl : the OpenGL internal format (0 where the GL backend has none).
    depth : a depth format.
    """

    name: str
    texel_bytes: int
    dtype: type
    float: bool
    srgb: bool
    vk: str
    gl: int
    depth: bool = False


FORMATS: dict[str, ImageFormat] = {
    f.name: f
    for f in (
        ImageFormat("rgba8", 4, np.uint8, False, False, "VK_FORMAT_R8G8B8A8_UNORM", 0x8058),
        ImageFormat("rgba8-srgb", 4, np.uint8, False, True, "VK_FORMAT_R8G8B8A8_SRGB", 0x8C43),
        ImageFormat("rgba16f", 8, np.float16, True, False, "VK_FORMAT_R16G16B16A16_SFLOAT", 0x881A),
        ImageFormat(
            "rgba32f", 16, np.float32, True, False, "VK_FORMAT_R32G32B32A32_SFLOAT", 0x8814
        ),
        ImageFormat("rgba32ui", 16, np.uint32, False, False, "VK_FORMAT_R32G32B32A32_UINT", 0x8D70),
        ImageFormat("d32f", 4, np.float32, True, False, "VK_FORMAT_D32_SFLOAT", 0x8CAC, True),
    )
}

# The depth buffer's format: 32-bit float with reversed depth keeps precision far away.
DEPTH_FORMAT = "d32f"
# The surfaces (G-buffer, vkenv/gpu/gbuffer.py): the normal, and the ids (view depth, object,
# material model, facing: exact integers up to 2^24)
GBUFFER_NORMAL_FORMAT, GBUFFER_IDS_FORMAT = "rgba16f", "rgba32f"
# ... and what a traced pixel's path from its centre starts from (shaders/glsl/gbuffer.frag
# locations 2-3): the interpolated normal and the triangle's own (full float: a mirror's
# reflection moves twice as far as its normal)
GBUFFER_TRACE_FORMATS = ("rgba32f", "rgba32f")
# the surfaces' colour outputs in location order (the depth buffer besides)
GBUFFER_COLOUR_FORMATS = (GBUFFER_NORMAL_FORMAT, GBUFFER_IDS_FORMAT, *GBUFFER_TRACE_FORMATS)
# The light traced paths carry to each pixel, from the compute pass that traces from the
# surfaces (shaders/glsl/trace_surfaces.comp; linear, unclamped)
TRACED_LIGHT_FORMAT = "rgba32f"


def fmt(name: str) -> ImageFormat:
    """The record of format ``name``; an unknown name is a programming error."""
    return FORMATS[name]


def level_size(size: int, level: int) -> int:
    return max(1, size >> level)


def mip_levels(size: int) -> int:
    """Number of levels of a full mip chain for a square face of ``size``: log2(size) + 1."""
    if size < 1:
        raise ValueError(f"cube size must be >= 1, got {size}")
    return int(size).bit_length()


def image_bytes(
    width: int, height: int, name: str, *, layers: int = 1, levels: int = 1, samples: int = 1
) -> int:
    """Texel bytes of an image: every layer, level and sample. The driver may pad each
    level for alignment (lavapipe adds 0.3 % to a 256² cube); this is the content."""
    texels = sum(level_size(width, lv) * level_size(height, lv) for lv in range(levels))
    return texels * layers * samples * FORMATS[name].texel_bytes


def cube_bytes(size: int, name: str, levels: int | None = None) -> int:
    """Texel bytes of a cube of ``size`` in format ``name`` with ``levels`` (default all)."""
    n = mip_levels(size) if levels is None else levels
    return image_bytes(size, size, name, layers=6, levels=n)


def cube_format(*, hdr: bool, lecture: bool, peak: float, equirect: bool) -> str:
    """The environment cube's format, for every backend.

    8-bit sRGB faces stay sRGB 8-bit (decoded to linear when sampled); the lecture's mode
    keeps them UNORM (no decode). HDR data are half float, or full float where they exceed
    the half-float range (nothing is clamped). An equirect source is converted by a compute
    shader into a storage image, which cannot be sRGB: it gets half float even when LDR.
    """
    if hdr:
        return "rgba32f" if peak > HALF_MAX else "rgba16f"
    if equirect:
        return "rgba16f"
    return "rgba8" if lecture else "rgba8-srgb"


def equirect_format(*, hdr: bool, lecture: bool) -> str:
    """The format an equirect image is uploaded in before its conversion to a cube."""
    if hdr:
        return "rgba32f"
    return "rgba8" if lecture else "rgba8-srgb"


def target_format(
    *, float_output: bool, lecture: bool, supersample: int = 1, accumulate: int = 1
) -> str:
    """The colour target: linear float for EXR/npy, else 8-bit (sRGB-encoding on store,
    or UNORM in the lecture's mode). A supersampled target is float too: its samples are
    averaged in linear light on the host, then encoded; so is one of accumulated passes."""
    if float_output or supersample > 1 or accumulate > 1:
        return "rgba32f"
    return "rgba8" if lecture else "rgba8-srgb"


# A multisampled sRGB picture keeps its samples sRGB-encoded in the UNORM format named
# here: its shaders encode once a pixel (frame.glsl target_colour), where lavapipe encodes
# into the sRGB format once a sample; the pass's resolve reads the samples through a view
# in the sRGB format, decoding each, averaging in linear light (vkenv/gpu/target.py).
SHADER_ENCODED = {"rgba8-srgb": "rgba8"}


def shader_encoded(color: str, samples: int) -> bool:
    """Whether a target of ``color`` at ``samples`` a pixel keeps its samples encoded
    (`SHADER_ENCODED`)."""
    return samples > 1 and color in SHADER_ENCODED


# The prefiltered map is half float (prefilter_ggx.comp's storage image is declared
# rgba16f). A full-float source above 65504 overflows its level 0: a known limit.
PREFILTERED_FORMAT = "rgba16f"
# Dynamic cube maps (vkenv.gpu.probe): linear radiance, the range of the HDR cubes.
PROBE_FORMAT = "rgba16f"
