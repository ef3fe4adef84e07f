"""The Vulkan instance and the validation layer's messages, for every context.

The bindings route every debug-utils callback through one global: one dispatcher here
hands each message to the context whose key travels in ``pUserData``.
"""

from __future__ import annotations

import itertools
from typing import Any

from ..errors import GpuError
from .vk import call, cstr, ffi, vk

VALIDATION_LAYER = "VK_LAYER_KHRONOS_validation"

_collectors: dict[int, list[str]] = {}
_keys = itertools.count(1)


class Reported:
    """Every message of every context in this process: a count, and the first
    `KEEP` texts (what the command line prints at exit)."""

    KEEP = 50

    def __init__(self) -> None:
        self.count = 0
        self.messages: list[str] = []

    def add(self, text: str) -> None:
        self.count += 1
        if len(self.messages) < self.KEEP:
            self.messages.append(text)


reported = Reported()


def _on_message(severity: int, types: int, data: Any, user: Any) -> int:
    key = int(ffi.cast("uintptr_t", user))
    text = cstr(data.pMessage) if data.pMessage != ffi.NULL else "(no message)"
    level = "error" if severity & vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT else "warning"
    line = f"[{level}] {text}"
    reported.add(line)
    messages = _collectors.get(key)
    if messages is not None:  # a context's collector lives from its creation to its close
        messages.append(line)
    return vk.VK_FALSE


def _create_instance(validation: bool, key: int) -> tuple[Any, list[Any]]:
    """The instance and the structs that must outlive it (the chained messenger's)."""
    app = vk.VkApplicationInfo(
        pApplicationName="vkenv",
        applicationVersion=1,
        pEngineName="vkenv",
        engineVersion=1,
        # 1.2: ray queries need its buffer device addresses; a 1.1 device still runs at
        # 1.1 (the version used is the lower of the two), which is all vkenv needs else
        apiVersion=vk.VK_MAKE_VERSION(1, 2, 0),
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
