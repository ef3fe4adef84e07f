"""The Vulkan context: one device and queue, submission, and every object made on them
(the instance is `instance.py`, device choice `devices.py`).

The context is the one factory of GPU objects: each wrapper registers itself here, and
`Context.close` waits for the device and destroys whatever is still alive, newest first.
"""

from __future__ import annotations

import os
import threading
import time
import warnings
from collections.abc import Callable
from typing import Any, Protocol

from ..errors import GpuError
from .devices import (
    LAYER_OUTPUT_EXT,
    NON_SEAMLESS_EXT,
    RAY_QUERY_EXTS,
    _assess,
    _device_extensions,
    choose_device,
)
from .heap import keep_frame_memory
from .instance import _collectors, _create_instance, _keys, _messenger_info
from .placement import spread_rasterizers, thread_ids
from .vk import LIFECYCLE, call, gpu_error, vk

FENCE_TIMEOUT_NS = 600 * 10**9
# A fence is waited for in slices this long, so that a signal (Ctrl-C, SIGTERM) reaches
# Python between them instead of after the whole submission.
WAIT_SLICE_NS = 50 * 10**6


class GpuObject(Protocol):
    label: str

    def destroy(self) -> None: ...


class Context:
    """One Vulkan instance, device and queue, and every object made on them.

    Parameters
    ----------
    device : index or part of a device name; None picks ``$VKENV_DEVICE``, else lavapipe,
        else the first suitable device.
    validation : enable the Khronos validation layer (with synchronization validation);
        every warning and error it reports is kept in `messages`. None (the default):
        on when the environment variable ``VKENV_VALIDATION`` is 1.

    A context may be shared between threads: submissions (record, submit, wait) and the
    object registry are serialised by one lock, so two renderers on one context take turns
    on its queue. Each thread should use its own `Renderer`.
    """

    def __init__(self, device: int | str | None = None, *, validation: bool | None = None):
        if validation is None:
            validation = os.environ.get("VKENV_VALIDATION") == "1"
        self.validation = validation
        self._key = next(_keys)
        self._objects: list[GpuObject] = []
        self._closed = False
        self._lock = threading.RLock()
        self.messages: list[str] = _collectors.setdefault(self._key, [])
        with LIFECYCLE:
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
        self.heap_kept = keep_frame_memory(self.info.type)  # lavapipe's frames: vkenv/gpu/heap.py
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
        extensions, chain, held = self._device_features()
        features = vk.VkPhysicalDeviceFeatures()
        info = vk.VkDeviceCreateInfo(
            pQueueCreateInfos=queue_infos,
            ppEnabledExtensionNames=extensions,
            pEnabledFeatures=features,
            pNext=chain,
        )
        with LIFECYCLE:
            threads = thread_ids()
            self.device = call("vkCreateDevice", vk.vkCreateDevice, self.physical, info, None)
            # lavapipe's rasterizer threads, a core each: vkenv/gpu/placement.py
            self.pinned = spread_rasterizers(self.info.type, threads)
        del held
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

    def _device_features(self) -> tuple[list[str], Any, list[Any]]:
        """The extensions to enable and the chain of feature structs that turns on what
        the device has and vkenv uses, with every struct of the chain (the outer ones
        keep no reference to the inner: they must be held until the device is made)."""
        extensions: list[str] = []
        chain = None
        if self.info.non_seamless_cube_map:
            extensions.append(NON_SEAMLESS_EXT)
            chain = vk.VkPhysicalDeviceNonSeamlessCubeMapFeaturesEXT(nonSeamlessCubeMap=vk.VK_TRUE)
        if self.info.layer_output:  # the six faces of a dynamic cube map in one pass
            extensions.append(LAYER_OUTPUT_EXT)
        inner = chain
        if self.info.multiview:  # or the same, as six views of a multiview pass
            chain = vk.VkPhysicalDeviceMultiviewFeatures(multiview=vk.VK_TRUE, pNext=inner)
        held = [inner, chain]  # each struct of the chain, alive until the device is made
        if self.info.ray_query:  # traced reflections: ray queries, their structures
            extensions += list(RAY_QUERY_EXTS)
            rq = vk.VkPhysicalDeviceRayQueryFeaturesKHR(rayQuery=vk.VK_TRUE, pNext=chain)
            accel = vk.VkPhysicalDeviceAccelerationStructureFeaturesKHR(
                accelerationStructure=vk.VK_TRUE, pNext=rq
            )
            # with this struct in the chain, the layer extension's features are named here
            # too (a device with the extension has them)
            layer = vk.VK_TRUE if self.info.layer_output else vk.VK_FALSE
            chain = vk.VkPhysicalDeviceVulkan12Features(
                sType=vk.VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES,
                bufferDeviceAddress=vk.VK_TRUE,
                shaderOutputViewportIndex=layer,
                shaderOutputLayer=layer,
                pNext=accel,
            )
            held += [rq, accel, chain]
        return extensions, chain, held

    def __repr__(self) -> str:
        state = "closed" if self._closed else f"{len(self._objects)} objects"
        return f"<Context {self.info.name if hasattr(self, 'info') else '?'!r} {state}>"

    @property
    def non_seamless_cube_map(self) -> bool:
        return self.info.non_seamless_cube_map

    # -- the object registry ------------------------------------------------------------
    def track(self, obj: GpuObject) -> None:
        with self._lock:
            if self._closed:
                raise GpuError(f"cannot create {obj.label!r}: the context is closed")
            self._objects.append(obj)

    def untrack(self, obj: GpuObject) -> None:
        with self._lock:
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
        with self._lock:
            cb = self.command_buffer
            call("vkResetCommandBuffer", vk.vkResetCommandBuffer, cb, 0)
            begin = vk.VkCommandBufferBeginInfo(
                flags=vk.VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT
            )
            call("vkBeginCommandBuffer", vk.vkBeginCommandBuffer, cb, begin)
            record(cb)
            call("vkEndCommandBuffer", vk.vkEndCommandBuffer, cb)
            self.submit_recorded(what, cb)

    def submit_recorded(self, what: str, cb: Any) -> None:
        """Submit an already recorded command buffer and wait for it."""
        with self._lock:
            if self._closed:
                raise GpuError(f"cannot submit {what}: the context is closed")
            cbs = [cb]
            submit = vk.VkSubmitInfo(pCommandBuffers=cbs)
            submits = [submit]
            call(f"vkQueueSubmit ({what})", vk.vkQueueSubmit, self.queue, 1, submits, self.fence)
            fences = [self.fence]
            try:
                self._wait(what, fences)
            except BaseException:
                # interrupted (Ctrl-C, SIGTERM) between slices: the work is bounded, so let
                # it finish, leaving the fence and command buffer reusable, then go on out
                vk.vkWaitForFences(self.device, 1, fences, vk.VK_TRUE, FENCE_TIMEOUT_NS)
                vk.vkResetFences(self.device, 1, fences)
                raise
            call("vkResetFences", vk.vkResetFences, self.device, 1, fences)

    def _wait(self, what: str, fences: list) -> None:
        deadline = time.monotonic() + FENCE_TIMEOUT_NS / 1e9
        while True:
            try:
                vk.vkWaitForFences(self.device, 1, fences, vk.VK_TRUE, WAIT_SLICE_NS)
                return
            except vk.VkTimeout:
                if time.monotonic() > deadline:
                    raise GpuError(
                        f"vkWaitForFences ({what}) returned VkTimeout: the GPU did not "
                        f"finish in {FENCE_TIMEOUT_NS // 10**9} s"
                    ) from None
            except vk.VkError as exc:
                raise gpu_error(f"vkWaitForFences ({what})", exc) from None

    def memory_type(self, type_bits: int, want: int, what: str) -> int:
        """Index of a memory type allowed by ``type_bits`` that has all ``want`` flags."""
        mp = self.memory_properties
        for i in range(mp.memoryTypeCount):
            if type_bits & (1 << i) and mp.memoryTypes[i].propertyFlags & want == want:
                return i
        raise GpuError(f"no memory type for {what} with flags {want:#x}")

    def wait_idle(self) -> None:
        """Wait until the device has finished everything submitted to it (holding the
        queue, as vkDeviceWaitIdle requires: another thread's submit waits)."""
        with self._lock:
            call("vkDeviceWaitIdle", vk.vkDeviceWaitIdle, self.device)

    def exclusive(self) -> threading.RLock:
        """The lock that serialises the context's queue and command pool: held while a
        command buffer of the pool is allocated, recorded or freed, and around every
        submission (Vulkan requires the host to synchronise them; threads sharing one
        context each build and close renderers)."""
        return self._lock

    def largest_heap(self) -> int:
        """Bytes of the device's largest memory heap."""
        mp = self.memory_properties
        return max(mp.memoryHeaps[i].size for i in range(mp.memoryHeapCount))

    def largest_image(self, fmt: str, samples: int) -> int:
        """Bytes of the largest colour target of format ``fmt`` with ``samples`` the device
        makes (its maxResourceSize: lavapipe's is 4 GiB less a byte)."""
        from .formats import FORMATS, SAMPLE_COUNTS

        props = vk.vkGetPhysicalDeviceImageFormatProperties(
            self.physical,
            FORMATS[fmt],
            vk.VK_IMAGE_TYPE_2D,
            vk.VK_IMAGE_TILING_OPTIMAL,
            vk.VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
            0,
        )
        if not props.sampleCounts & SAMPLE_COUNTS[samples]:
            return 0
        return int(props.maxResourceSize)

    # -- teardown -----------------------------------------------------------------------
    def close(self) -> None:
        """Wait for the device, destroy every live object newest first, then the device
        and instance. Safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._close()

    def _close(self) -> None:
        with LIFECYCLE:  # takes turns with every other context's (vk.LIFECYCLE)
            self._destroy_all()

    def _destroy_all(self) -> None:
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
        _collectors.pop(self._key, None)  # the messages stay in self.messages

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


_shared: dict[tuple, Context] = {}
_shared_lock = threading.Lock()
_at_exit: list[bool] = []


def shared_context(device: int | str | None = None, validation: bool | None = None) -> Context:
    """One `Context` per (device, validation) for the whole process, made on first use and
    closed at exit (`close_shared`): what `vkenv.render` renders on, so that repeated calls
    reuse one device instead of growing memory (lavapipe keeps some 10 MiB of address
    space per device ever made). Safe to call from any thread."""
    import atexit

    if validation is None:
        validation = os.environ.get("VKENV_VALIDATION") == "1"
    key = (device, validation)
    with _shared_lock:
        ctx = _shared.get(key)
        if ctx is None or ctx._closed:
            if not _at_exit:
                atexit.register(close_shared)
                _at_exit.append(True)
            ctx = _shared[key] = Context(device, validation=validation)
        return ctx


def close_shared() -> None:
    """Close every context `shared_context` made."""
    with _shared_lock:
        for ctx in _shared.values():
            ctx.close()
        _shared.clear()
