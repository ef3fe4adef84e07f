"""The OpenGL comparison backend: the lecture's GLSL 400 shaders through moderngl on EGL.

The only package of vkenv that imports `moderngl`. Without EGL or moderngl it raises a
`GpuError` naming what to install; Vulkan rendering does not need any of it.
"""

from .renderer import GLRenderer, open_gl

__all__ = ["GLRenderer", "open_gl"]
