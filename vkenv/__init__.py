"""vkenv: environment-mapped reflections rendered offscreen on Vulkan.

``import vkenv`` does no Vulkan work and needs no Vulkan loader; the GPU is touched only
when a `Renderer` is made.
"""

from .errors import (
    GpuError,
    ImageError,
    MemoryBudgetError,
    MeshError,
    SceneError,
    ValidationError,
    VkenvError,
)
from .materials import KR_PRESETS, Material
from .renderer import AOVS, Picture, Renderer, render
from .scene import Camera, Environment, RenderSettings, Scene, SceneObject
from .scenefile import default_scene, load_scene, scene_from_dict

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
