"""The Vulkan context: instance, validation messages, device choice, queue and submission.

The context is the one factory of GPU objects: each wrapper registers itself here, and
`Context.close` waits for the device and destroys whatever is still alive, newest first.
"""

from __future__ import annotations

import itertools
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from ..errors import GpuError
from .formats import FORMATS
from .vk import api_version_str, call, cstr, ffi, vk

VALIDATION_LAYER = "VK_LAYER_KHRONOS_validation"
NON_SEAMLESS_EXT = "VK_EXT_non_seamless_cube_map"
FENCE_TIMEOUT_NS = 600 * 10**9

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


class GpuObject(Protocol):
    label: str

    def destroy(self) -> None: ...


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

    @property
    def suitable(self) -> bool:
        return not self.reasons

    @property
    def is_lavapipe(self) -> bool:
        return self.type == "CPU" and "llvmpipe" in self.name


# The bindings route every debug-utils callback through one global: one dispatcher here
# hands each message to the context whose key travels in pUserData.
_collectors: dict[int, list[str]] = {}
_keys = itertools.count(1)


def _on_message(severity: int, types: int, data: Any, user: Any) -> int:
    key = int(ffi.cast("uintptr_t", user))
    text = cstr(data.pMessage) if data.pMessage != ffi.NULL else "(no message)"
    level = "error" if severity & vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT else "warning"
    _collectors.setdefault(key, []).append(f"[{level}] {text}")
    return vk.VK_FALSE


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
    return DeviceInfo(
        index=index,
        name=cstr(props.deviceName),
        type=DEVICE_TYPES.get(props.deviceType, "unknown"),
        api_version=api_version_str(props.apiVersion),
        queue_family=family,
        non_seamless_cube_map=NON_SEAMLESS_EXT in extensions,
        reasons=tuple(reasons),
    )


def _device_extensions(pd: Any) -> set[str]:
    return {cstr(e.extensionName) for e in vk.vkEnumerateDeviceExtensionProperties(pd, None)}


def _create_instance(validation: bool, key: int) -> tuple[Any, list[Any]]:
    """The instance and the structs that must outlive it (the chained messenger's)."""
    app = vk.VkApplicationInfo(
        pApplicationName="vkenv",
        applicationVersion=1,
        pEngineName="vkenv",
        engineVersion=1,
        apiVersion=vk.VK_MAKE_VERSION(1, 1, 0),
    )
    layers: list[str] = []
    extensions: list[str] = []
    chain = None
    keep: list[Any] = [app]
    if validation:
        available = {cstr(p.layerName) for p in vk.vkEnumerateInstanceLayerProperties()}
        if VALIDATION_LAYER not in available:
            raise GpuError(
                f"validation was asked for but {VALIDATION_LAYER} is not installed; "
                "on Debian: apt-get install vulkan-validationlayers"
            )
        layers = [VALIDATION_LAYER]
        extensions = [vk.VK_EXT_DEBUG_UTILS_EXTENSION_NAME]
        enables = [vk.VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT]
        features = vk.VkValidationFeaturesEXT(pEnabledValidationFeatures=enables)
        # Chained into instance creation so that messages of vkCreate/DestroyInstance
        # (leaked objects included) are collected too.
        chain = _messenger_info(key, pNext=features)
        keep += [enables, features, chain]
    info = vk.VkInstanceCreateInfo(
        pApplicationInfo=app,
        ppEnabledLayerNames=layers,
        ppEnabledExtensionNames=extensions,
        pNext=chain,
    )
    keep += [layers, extensions, info]
    return call("vkCreateInstance", vk.vkCreateInstance, info, None), keep


def _messenger_info(key: int, pNext: Any = None) -> Any:
    sev = (
        vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT
        | vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT
    )
    types = (
        vk.VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT
        | vk.VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT
        | vk.VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT
    )
    return vk.VkDebugUtilsMessengerCreateInfoEXT(
        pNext=pNext,
        messageSeverity=sev,
        messageType=types,
        pfnUserCallback=_on_message,
        pUserData=ffi.cast("void*", key),
    )


def list_devices() -> list[DeviceInfo]:
    """Every Vulkan physical device with its suitability; an instance lives only meanwhile."""
    instance, _keep = _create_instance(False, 0)
    try:
        pds = vk.vkEnumeratePhysicalDevices(instance)
        return [_assess(i, pd, _device_extensions(pd)) for i, pd in enumerate(pds)]
    finally:
        vk.vkDestroyInstance(instance, None)


def choose_device(infos: list[DeviceInfo], want: int | str | None) -> DeviceInfo:
    """The device named by ``want`` (index or part of the name), else lavapipe, else the first
    suitable one. Raises `GpuError` saying why each candidate was rejected."""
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
    return next((d for d in suitable if d.is_lavapipe), suitable[0])


class Context:
    """One Vulkan instance, device and queue, and every object made on them.

    Parameters
    ----------
    device : index or part of a device name; None picks ``$VKENV_DEVICE``, else lavapipe,
        else the first suitable device.
    validation : enable the Khronos validation layer (with synchronization validation);
        every warning and error it reports is kept in `messages`.
    """

    def __init__(self, device: int | str | None = None, *, validation: bool = False):
        self.validation = validation
        self._key = next(_keys)
        self._objects: list[GpuObject] = []
        self._closed = False
        self.messages: list[str] = _collectors.setdefault(self._key, [])
        self.instance, self._keep = _create_instance(validation, self._key)
        self.messenger = None
        try:
            self._init_device(device)
        except BaseException:
            self.close()
            raise

    def _init_device(self, want: int | str | None) -> None:
        if self.validation:
            create = vk.vkGetInstanceProcAddr(self.instance, "vkCreateDebugUtilsMessengerEXT")
            info = _messenger_info(self._key)
            self.messenger = call(
                "vkCreateDebugUtilsMessengerEXT", create, self.instance, info, None
            )
        pds = call("vkEnumeratePhysicalDevices", vk.vkEnumeratePhysicalDevices, self.instance)
        exts = [_device_extensions(pd) for pd in pds]
        self.devices = [_assess(i, pd, e) for i, (pd, e) in enumerate(zip(pds, exts, strict=True))]
        self.info = choose_device(self.devices, want)
        self.physical = pds[self.info.index]
        self.properties = vk.vkGetPhysicalDeviceProperties(self.physical)
        self.limits = self.properties.limits
        self.memory_properties = vk.vkGetPhysicalDeviceMemoryProperties(self.physical)
        self.queue_family = self.info.queue_family
        priorities = [1.0]
        queue_info = vk.VkDeviceQueueCreateInfo(
            queueFamilyIndex=self.queue_family, queueCount=1, pQueuePriorities=priorities
        )
        queue_infos = [queue_info]
        extensions: list[str] = []
        chain = None
        if self.info.non_seamless_cube_map:
            extensions.append(NON_SEAMLESS_EXT)
            chain = vk.VkPhysicalDeviceNonSeamlessCubeMapFeaturesEXT(nonSeamlessCubeMap=vk.VK_TRUE)
        features = vk.VkPhysicalDeviceFeatures()
        info = vk.VkDeviceCreateInfo(
            pQueueCreateInfos=queue_infos,
            ppEnabledExtensionNames=extensions,
            pEnabledFeatures=features,
            pNext=chain,
        )
        self.device = call("vkCreateDevice", vk.vkCreateDevice, self.physical, info, None)
        self.queue = vk.vkGetDeviceQueue(self.device, self.queue_family, 0)
        pool_info = vk.VkCommandPoolCreateInfo(
            queueFamilyIndex=self.queue_family,
            flags=vk.VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT,
        )
        self.command_pool = call(
            "vkCreateCommandPool", vk.vkCreateCommandPool, self.device, pool_info, None
        )
        alloc = vk.VkCommandBufferAllocateInfo(
            commandPool=self.command_pool,
            level=vk.VK_COMMAND_BUFFER_LEVEL_PRIMARY,
            commandBufferCount=1,
        )
        self.command_buffer = call(
            "vkAllocateCommandBuffers", vk.vkAllocateCommandBuffers, self.device, alloc
        )[0]
        self.fence = call(
            "vkCreateFence", vk.vkCreateFence, self.device, vk.VkFenceCreateInfo(), None
        )

    def __repr__(self) -> str:
        state = "closed" if self._closed else f"{len(self._objects)} objects"
        return f"<Context {self.info.name if hasattr(self, 'info') else '?'!r} {state}>"

    @property
    def non_seamless_cube_map(self) -> bool:
        return self.info.non_seamless_cube_map

    # -- the object registry ------------------------------------------------------------
    def track(self, obj: GpuObject) -> None:
        if self._closed:
            raise GpuError(f"cannot create {obj.label!r}: the context is closed")
        self._objects.append(obj)

    def untrack(self, obj: GpuObject) -> None:
        if obj in self._objects:
            self._objects.remove(obj)

    def allocated_bytes(self) -> int:
        """Device memory held now by live buffers and images (their allocations' sizes)."""
        return sum(getattr(o, "memory_size", 0) for o in self._objects)

    def content_bytes(self) -> int:
        """Texel and buffer bytes held now by live images and buffers: what a plan counts
        (`vkenv.formats.image_bytes`), without the driver's alignment padding."""
        return sum(getattr(o, "content_bytes", 0) for o in self._objects)

    def live_objects(self) -> list[str]:
        """Labels of objects created and not yet destroyed."""
        return [repr(o) for o in self._objects]

    # -- submission ---------------------------------------------------------------------
    def submit(self, what: str, record: Callable[[Any], None]) -> None:
        """Record commands with ``record(command_buffer)``, submit them and wait."""
        cb = self.command_buffer
        call("vkResetCommandBuffer", vk.vkResetCommandBuffer, cb, 0)
        begin = vk.VkCommandBufferBeginInfo(flags=vk.VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT)
        call("vkBeginCommandBuffer", vk.vkBeginCommandBuffer, cb, begin)
        record(cb)
        call("vkEndCommandBuffer", vk.vkEndCommandBuffer, cb)
        self.submit_recorded(what, cb)

    def submit_recorded(self, what: str, cb: Any) -> None:
        """Submit an already recorded command buffer and wait for it."""
        cbs = [cb]
        submit = vk.VkSubmitInfo(pCommandBuffers=cbs)
        submits = [submit]
        call(f"vkQueueSubmit ({what})", vk.vkQueueSubmit, self.queue, 1, submits, self.fence)
        fences = [self.fence]
        call(
            f"vkWaitForFences ({what})",
            vk.vkWaitForFences,
            self.device,
            1,
            fences,
            vk.VK_TRUE,
            FENCE_TIMEOUT_NS,
        )
        call("vkResetFences", vk.vkResetFences, self.device, 1, fences)

    def memory_type(self, type_bits: int, want: int, what: str) -> int:
        """Index of a memory type allowed by ``type_bits`` that has all ``want`` flags."""
        mp = self.memory_properties
        for i in range(mp.memoryTypeCount):
            if type_bits & (1 << i) and mp.memoryTypes[i].propertyFlags & want == want:
                return i
        raise GpuError(f"no memory type for {what} with flags {want:#x}")

    def wait_idle(self) -> None:
        """Wait until the device has finished everything submitted to it."""
        call("vkDeviceWaitIdle", vk.vkDeviceWaitIdle, self.device)

    def largest_heap(self) -> int:
        """Bytes of the device's largest memory heap."""
        mp = self.memory_properties
        return max(mp.memoryHeaps[i].size for i in range(mp.memoryHeapCount))

    # -- teardown -----------------------------------------------------------------------
    def close(self) -> None:
        """Wait for the device, destroy every live object newest first, then the device
        and instance. Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        dev = getattr(self, "device", None)
        if dev is not None:
            vk.vkDeviceWaitIdle(dev)
            for obj in reversed(list(self._objects)):
                obj.destroy()
            if getattr(self, "fence", None) is not None:
                vk.vkDestroyFence(dev, self.fence, None)
            if getattr(self, "command_pool", None) is not None:
                vk.vkDestroyCommandPool(dev, self.command_pool, None)
            vk.vkDestroyDevice(dev, None)
        if self.messenger is not None:
            destroy = vk.vkGetInstanceProcAddr(self.instance, "vkDestroyDebugUtilsMessengerEXT")
            destroy(self.instance, self.messenger, None)
        vk.vkDestroyInstance(self.instance, None)
        self._keep.clear()

    def __enter__(self) -> Context:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        if not getattr(self, "_closed", True):
            warnings.warn(
                "vkenv Context was not closed; call close() or use 'with'",
                ResourceWarning,
                stacklevel=1,
            )
