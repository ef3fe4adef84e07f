"""The Vulkan layer: the only package of vkenv that imports the `vulkan` bindings.

Importing it loads ``libvulkan.so.1``; a machine without the loader gets a `GpuError`
that names the package to install.
"""

from .context import Context
from .devices import DeviceInfo, list_devices

__all__ = ["Context", "DeviceInfo", "list_devices"]
