"""vkenv: environment-mapped reflections rendered offscreen on Vulkan.

``import vkenv`` does no Vulkan work and needs no Vulkan loader; the GPU is touched only
when a `Renderer` is made.
"""

from typing import TYPE_CHECKING, Any

from .errors import (
    GpuError,
    ImageError,
    MemoryBudgetError,
    MeshError,
    SceneError,
    ValidationError,
    VkenvError,
)

# The rest is imported when first named (`vkenv.Renderer`, `from vkenv import Scene`): a
# command's start-up (`vkenv --help`) pays for numpy and the renderer only if it uses them.
_LAZY = {
    "KR_PRESETS": "materials",
    "Material": "materials",
    "AOVS": "renderer",
    "Picture": "pictures",
    "Renderer": "renderer",
    "render": "once",
    "Camera": "scene",
    "Environment": "scene",
    "RenderSettings": "scene",
    "Scene": "scene",
    "SceneObject": "scene",
    "default_scene": "scenefile",
    "load_scene": "scenefile",
    "scene_from_dict": "scenefile",
}

if TYPE_CHECKING:
    from .materials import KR_PRESETS, Material
    from .once import render
    from .pictures import Picture
    from .renderer import AOVS, Renderer
    from .scene import Camera, Environment, RenderSettings, Scene, SceneObject
    from .scenefile import default_scene, load_scene, scene_from_dict


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'vkenv' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])


__version__ = "0.1.0"

__all__ = [
    "AOVS",
    "KR_PRESETS",
    "Camera",
    "Environment",
    "GpuError",
    "ImageError",
    "Material",
    "MemoryBudgetError",
    "MeshError",
    "Picture",
    "RenderSettings",
    "Renderer",
    "Scene",
    "SceneError",
    "SceneObject",
    "ValidationError",
    "VkenvError",
    "default_scene",
    "load_scene",
    "render",
    "scene_from_dict",
]
