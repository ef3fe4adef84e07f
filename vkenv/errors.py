"""The one error tree of vkenv: every failure a user can cause is a `VkenvError`."""

from __future__ import annotations


class VkenvError(Exception):
    """Base class: the CLI prints its message on one line and exits non-zero."""


class SceneError(VkenvError):
    """A scene file or scene dictionary is invalid; the message names the field."""


class ImageError(VkenvError):
    """An image file (environment face, equirect, output) cannot be read or written."""


class MeshError(VkenvError):
    """A mesh file cannot be loaded or holds no usable triangles."""


class GpuError(VkenvError):
    """Vulkan is missing, no device fits, or a Vulkan call failed."""
