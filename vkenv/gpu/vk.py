"""Loads the `vulkan` bindings and turns their bare exceptions into `GpuError`s.

Keep-alive rule (bindings issue #94): a list of structs passed to a call is copied into a
C array, but its elements and what they point to are not kept alive. Every such list is
bound to a local name in the function that makes the call, so it outlives the call.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from ..errors import GpuError

try:
    import vulkan as vk
    from vulkan import ffi
except OSError as exc:  # the bindings raise OSError when libvulkan.so.1 cannot be opened
    raise GpuError(
        "the Vulkan loader (libvulkan.so.1) is not installed; on Debian: "
        "apt-get install libvulkan1 mesa-vulkan-drivers"
    ) from exc

__all__ = ["LIFECYCLE", "api_version_str", "call", "cstr", "ffi", "gpu_error", "vk"]

# Creating and destroying instances, devices and objects take turns across every context
# of the process: on lavapipe 25.0.7 under the validation layer, one thread's
# vkDestroyInstance while another thread destroyed a buffer of its own device crashed the
# process (once in five runs of the suite). The calls are few; the lock costs nothing.
LIFECYCLE = threading.RLock()


_HINTS = {
    "VkErrorOutOfDeviceMemory": "the device is out of memory: use a smaller image or cube",
    "VkErrorOutOfHostMemory": "the host is out of memory",
    "VkErrorIncompatibleDriver": "no Vulkan driver: on Debian, apt-get install mesa-vulkan-drivers",
    "VkErrorInitializationFailed": "the driver failed to initialise",
    "VkErrorLayerNotPresent": "the validation layer is missing: apt-get install "
    "vulkan-validationlayers",
    "VkErrorExtensionNotPresent": "a required extension is missing",
    "VkErrorFeatureNotPresent": "a required device feature is missing",
    "VkErrorDeviceLost": "the device was lost",
    "VkTimeout": "the GPU did not finish in time",
}


def call(what: str, fn: Callable[..., Any], *args: Any) -> Any:
    """Run a Vulkan call; a failure becomes a `GpuError` naming ``what`` and the result code."""
    try:
        return fn(*args)
    except (vk.VkError, vk.VkException) as exc:
        raise gpu_error(what, exc) from None


def gpu_error(what: str, exc: Exception) -> GpuError:
    """The `GpuError` for a failed call: an error code (``VkError``) or a positive
    non-success code (VK_TIMEOUT, ...)."""
    name = type(exc).__name__
    if isinstance(exc, vk.VkError):
        hint = _HINTS.get(name, "")
        return GpuError(f"{what} failed with {name}" + (f": {hint}" if hint else ""))
    return GpuError(f"{what} returned {name}: {_HINTS.get(name, 'not ready')}")


def cstr(chars: Any) -> str:
    """A fixed-size ``char[]`` field of a Vulkan struct as a Python string."""
    if isinstance(chars, str):
        return chars
    return ffi.string(chars).decode("utf-8", errors="replace")


def api_version_str(v: int) -> str:
    return f"{v >> 22}.{(v >> 12) & 0x3FF}.{v & 0xFFF}"
