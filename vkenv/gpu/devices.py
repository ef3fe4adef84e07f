"""Physical devices: what each can do, why one cannot be used, and which one is chosen."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from ..errors import GpuError
from .formats import FORMATS
from .instance import _create_instance
from .vk import LIFECYCLE, api_version_str, cstr, vk

NON_SEAMLESS_EXT = "VK_EXT_non_seamless_cube_map"
# a vertex shader may write gl_Layer: a dynamic cube map's six faces drawn in one pass
# ray queries: the query, the structures it needs, and the deferred operations they need
RAY_QUERY_EXTS = (
    "VK_KHR_ray_query",
    "VK_KHR_acceleration_structure",
    "VK_KHR_deferred_host_operations",
)
LAYER_OUTPUT_EXT = "VK_EXT_shader_viewport_index_layer"

_F = vk
# Format features every path needs: (format name, features, what for).
REQUIRED_FORMAT_FEATURES = (
    (
        "rgba8-srgb",
        _F.VK_FORMAT_FEATURE_SAMPLED_IMAGE_FILTER_LINEAR_BIT
        | _F.VK_FORMAT_FEATURE_BLIT_SRC_BIT
        | _F.VK_FORMAT_FEATURE_BLIT_DST_BIT
        | _F.VK_FORMAT_FEATURE_COLOR_ATTACHMENT_BIT,
        "LDR cube maps, mip blits and PNG targets",
    ),
    (
        "rgba8",
        _F.VK_FORMAT_FEATURE_SAMPLED_IMAGE_FILTER_LINEAR_BIT
        | _F.VK_FORMAT_FEATURE_BLIT_SRC_BIT
        | _F.VK_FORMAT_FEATURE_BLIT_DST_BIT
        | _F.VK_FORMAT_FEATURE_COLOR_ATTACHMENT_BIT,
        "the lecture's UNORM mode",
    ),
    (
        "rgba16f",
        _F.VK_FORMAT_FEATURE_SAMPLED_IMAGE_FILTER_LINEAR_BIT
        | _F.VK_FORMAT_FEATURE_BLIT_SRC_BIT
        | _F.VK_FORMAT_FEATURE_BLIT_DST_BIT
        | _F.VK_FORMAT_FEATURE_STORAGE_IMAGE_BIT,
        "HDR cube maps and equirect conversion",
    ),
    (
        "rgba32f",
        _F.VK_FORMAT_FEATURE_COLOR_ATTACHMENT_BIT | _F.VK_FORMAT_FEATURE_SAMPLED_IMAGE_BIT,
        "float output targets",
    ),
    ("d32f", _F.VK_FORMAT_FEATURE_DEPTH_STENCIL_ATTACHMENT_BIT, "the depth buffer"),
)

DEVICE_TYPES = {
    vk.VK_PHYSICAL_DEVICE_TYPE_OTHER: "other",
    vk.VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: "integrated GPU",
    vk.VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: "discrete GPU",
    vk.VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: "virtual GPU",
    vk.VK_PHYSICAL_DEVICE_TYPE_CPU: "CPU",
}


@dataclass(frozen=True)
class DeviceInfo:
    """What vkenv knows of one physical device, and why it cannot be used if so."""

    index: int
    name: str
    type: str
    api_version: str
    queue_family: int | None
    non_seamless_cube_map: bool
    reasons: tuple[str, ...]
    sample_counts: tuple[int, ...] = (1,)  # multisample counts colour and depth both allow
    layer_output: bool = False  # LAYER_OUTPUT_EXT: one way to draw six faces in a pass
    multiview: int = 0  # views a multiview render pass may have (0: no multiview)
    # ray queries against acceleration structures (traced reflections' faster traversal);
    # VKENV_RAY_QUERY=0 hides them (the BVH path, as on a device without them)
    ray_query: bool = False
    driver: str = ""  # the driver's own words on its version ("Mesa 25.0.7 (LLVM 15.0.6)")

    @property
    def suitable(self) -> bool:
        return not self.reasons


def _assess(index: int, pd: Any, extensions: set[str]) -> DeviceInfo:
    props = vk.vkGetPhysicalDeviceProperties(pd)
    reasons = []
    if props.apiVersion < vk.VK_MAKE_VERSION(1, 1, 0):
        reasons.append(f"Vulkan {api_version_str(props.apiVersion)} < 1.1")
    family = None
    want = vk.VK_QUEUE_GRAPHICS_BIT | vk.VK_QUEUE_COMPUTE_BIT
    for i, q in enumerate(vk.vkGetPhysicalDeviceQueueFamilyProperties(pd)):
        if q.queueFlags & want == want:
            family = i
            break
    if family is None:
        reasons.append("no queue family does both graphics and compute")
    for name, need, purpose in REQUIRED_FORMAT_FEATURES:
        have = vk.vkGetPhysicalDeviceFormatProperties(pd, FORMATS[name]).optimalTilingFeatures
        if have & need != need:
            reasons.append(f"format {name} lacks features needed for {purpose}")
    lim = props.limits
    allowed = lim.framebufferColorSampleCounts & lim.framebufferDepthSampleCounts
    return DeviceInfo(
        sample_counts=tuple(c for c in (1, 2, 4, 8, 16, 32, 64) if allowed & c),
        index=index,
        name=cstr(props.deviceName),
        type=DEVICE_TYPES.get(props.deviceType, "unknown"),
        api_version=api_version_str(props.apiVersion),
        queue_family=family,
        non_seamless_cube_map=NON_SEAMLESS_EXT in extensions,
        layer_output=LAYER_OUTPUT_EXT in extensions,
        multiview=_multiview_views(pd, props.apiVersion),
        ray_query=_ray_query(pd, props.apiVersion, extensions),
        driver=_driver_info(pd, props),
        reasons=tuple(reasons),
    )


def _multiview_views(pd: Any, api: int) -> int:
    """The views of a multiview render pass the device draws (core in Vulkan 1.1), 0 if
    it has no multiview."""
    if api < vk.VK_MAKE_VERSION(1, 1, 0):
        return 0
    features = vk.VkPhysicalDeviceMultiviewFeatures()
    vk.vkGetPhysicalDeviceFeatures2(pd, vk.VkPhysicalDeviceFeatures2(pNext=features))
    if not features.multiview:
        return 0
    props = vk.VkPhysicalDeviceMultiviewProperties()
    vk.vkGetPhysicalDeviceProperties2(pd, vk.VkPhysicalDeviceProperties2(pNext=props))
    return int(props.maxMultiviewViewCount)


def _driver_info(pd: Any, props: Any) -> str:
    """The driver's name and version as it gives them (Vulkan 1.2's driver properties),
    else its version number."""
    if props.apiVersion < vk.VK_MAKE_VERSION(1, 2, 0):
        return api_version_str(props.driverVersion)
    driver = vk.VkPhysicalDeviceDriverProperties(
        sType=vk.VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES
    )
    vk.vkGetPhysicalDeviceProperties2(pd, vk.VkPhysicalDeviceProperties2(pNext=driver))
    return f"{cstr(driver.driverName)} {cstr(driver.driverInfo)}".strip()


def _ray_query(pd: Any, api: int, extensions: set[str]) -> bool:
    """Whether the device can trace ray queries from a fragment shader: Vulkan 1.2 (buffer
    device addresses), the three extensions and their features."""
    if os.environ.get("VKENV_RAY_QUERY", "1") == "0":
        return False
    if api < vk.VK_MAKE_VERSION(1, 2, 0) or not set(RAY_QUERY_EXTS) <= extensions:
        return False
    rq = vk.VkPhysicalDeviceRayQueryFeaturesKHR()
    accel = vk.VkPhysicalDeviceAccelerationStructureFeaturesKHR(pNext=rq)
    v12 = vk.VkPhysicalDeviceVulkan12Features(
        sType=vk.VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES, pNext=accel
    )
    vk.vkGetPhysicalDeviceFeatures2(pd, vk.VkPhysicalDeviceFeatures2(pNext=v12))
    return bool(v12.bufferDeviceAddress and accel.accelerationStructure and rq.rayQuery)


def _device_extensions(pd: Any) -> set[str]:
    return {cstr(e.extensionName) for e in vk.vkEnumerateDeviceExtensionProperties(pd, None)}


def list_devices() -> list[DeviceInfo]:
    """Every Vulkan physical device with its suitability; an instance lives only meanwhile."""
    with LIFECYCLE:
        instance, _keep = _create_instance(False, 0)
    try:
        pds = vk.vkEnumeratePhysicalDevices(instance)
        return [_assess(i, pd, _device_extensions(pd)) for i, pd in enumerate(pds)]
    finally:
        with LIFECYCLE:
            vk.vkDestroyInstance(instance, None)


# Which suitable device is used when none is named: a real GPU before lavapipe.
PREFERENCE = ("discrete GPU", "integrated GPU", "virtual GPU", "other", "unknown", "CPU")


def choose_device(infos: list[DeviceInfo], want: int | str | None) -> DeviceInfo:
    """The device named by ``want`` (index or part of the name) or by the environment
    variable VKENV_DEVICE, else the first suitable one in `PREFERENCE` order (a discrete
    GPU first, lavapipe last). Raises `GpuError` saying why each candidate was rejected."""
    if not infos:
        raise GpuError(
            "no Vulkan device found; for the CPU driver lavapipe, on Debian: "
            "apt-get install mesa-vulkan-drivers"
        )
    if want is None:
        want = os.environ.get("VKENV_DEVICE") or None
    if want is not None:
        if isinstance(want, int) or str(want).isdigit():
            idx = int(want)
            if not 0 <= idx < len(infos):
                raise GpuError(
                    f"device index {idx} out of range: {len(infos)} devices (see 'vkenv devices')"
                )
            found = [infos[idx]]
        else:
            found = [d for d in infos if str(want).lower() in d.name.lower()]
            if not found:
                names = ", ".join(repr(d.name) for d in infos)
                raise GpuError(f"no device matches {want!r}; devices: {names}")
        dev = found[0]
        if not dev.suitable:
            raise GpuError(
                f"device {dev.index} ({dev.name}) cannot be used: " + "; ".join(dev.reasons)
            )
        return dev
    suitable = [d for d in infos if d.suitable]
    if not suitable:
        why = "; ".join(f"{d.name}: {', '.join(d.reasons)}" for d in infos)
        raise GpuError(f"no Vulkan device can render: {why}")
    return min(suitable, key=lambda d: (PREFERENCE.index(d.type), d.index))
