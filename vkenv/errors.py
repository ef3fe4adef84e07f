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


def optional(module: str, extra: str, what: str):
    """Import ``module``, an optional dependency; when it is missing, a `VkenvError` saying
    which extra installs it (``what`` is the feature that needs it)."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise VkenvError(
            f"{what} needs the Python package {module.split('.')[0]!r}: "
            f"pip install 'vkenv[{extra}]' (tools/install.sh installs it)"
        ) from exc
