"""The Vulkan layer: the only package of vkenv that imports the `vulkan` bindings.

Importing it loads ``libvulkan.so.1``; a machine without the loader gets a `GpuError`
that names the package to install.
"""

from .context import Context, close_shared, shared_context
from .devices import DeviceInfo, list_devices

__all__ = ["Context", "DeviceInfo", "close_shared", "list_devices", "shared_context"]
