"""The traced scene's acceleration structures (VK_KHR_acceleration_structure), for ray
queries (shaders/glsl/trace_rq.glsl): a bottom-level structure a mesh that can be hit
(object space, opaque triangles, shared by the objects that draw it), one of the unit
sphere's box for analytic spheres (its hits are the shader's), and a top-level structure
of the hittable objects, each instance placed by its model matrix with its object number
as custom index. Built once, on the device, in one submission; the builds' inputs and
scratch are freed once it is done.

Traps of the bindings met here: the address calls' wrappers return their input, so the
addresses come from the C functions; the size query gets a struct of ours with its sType;
an instance record has bitfields, so the 64 bytes are packed here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from . import sync
from .commands import upload_buffer
from .resources import Buffer, Composite, Handle
from .vk import call, ffi, vk

# VkAccelerationStructureInstanceKHR, packed: the 3x4 transform, custom index (24 bits)
# and mask (8), shader binding offset (24) and flags (8), the structure's address
INSTANCE = np.dtype(
    [("transform", "<f4", (12,)), ("index_mask", "<u4"), ("offset_flags", "<u4"), ("blas", "<u8")]
)
CULL_DISABLE = vk.VK_GEOMETRY_INSTANCE_TRIANGLE_FACING_CULL_DISABLE_BIT_KHR
INPUT = ("accel-input", "device-address")


def _geometry(kind: int, field: str, data: Any, flags: int = 0) -> Any:
    """A one-element array of VkAccelerationStructureGeometryKHR of ``kind`` whose union
    member ``field`` holds ``data`` (triangles, aabbs or instances)."""
    return ffi.new(
        "VkAccelerationStructureGeometryKHR[1]",
        [
            {
                "sType": vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR,
                "geometryType": kind,
                "geometry": {field: data},
                "flags": flags,
            }
        ],
    )


def _ext(ctx: Any, name: str) -> Any:
    return vk.vkGetDeviceProcAddr(ctx.device, name)


def buffer_address(ctx: Any, buffer: Buffer) -> int:
    info = ffi.new(
        "VkBufferDeviceAddressInfo*",
        {"sType": vk.VK_STRUCTURE_TYPE_BUFFER_DEVICE_ADDRESS_INFO, "buffer": buffer.handle},
    )
    return int(vk.lib.vkGetBufferDeviceAddress(ctx.device, info))


class AccelerationStructure(Handle):
    kind = "AccelerationStructure"

    def __init__(self, ctx: Any, label: str, kind: int, size: int):
        self.storage = Buffer(ctx, f"{label}-storage", size, ("accel-storage", "device-address"))
        info = vk.VkAccelerationStructureCreateInfoKHR(
            buffer=self.storage.handle, size=size, type=kind
        )
        create = _ext(ctx, "vkCreateAccelerationStructureKHR")
        try:
            handle = call(
                f"vkCreateAccelerationStructureKHR ({label})", create, ctx.device, info, None
            )
        except BaseException:
            self.storage.destroy()
            raise
        super().__init__(ctx, label, handle, _ext(ctx, "vkDestroyAccelerationStructureKHR"))
        raw = vk.lib.vkGetDeviceProcAddr(ctx.device, b"vkGetAccelerationStructureDeviceAddressKHR")
        get = ffi.cast("PFN_vkGetAccelerationStructureDeviceAddressKHR", raw)
        where = ffi.new(
            "VkAccelerationStructureDeviceAddressInfoKHR*",
            {
                "sType": vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_DEVICE_ADDRESS_INFO_KHR,
                "accelerationStructure": handle,
            },
        )
        self.address = int(get(ctx.device, where))

    def destroy(self) -> None:
        super().destroy()
        self.storage.destroy()


class _Build:
    """One structure's build: its geometry, sizes, scratch and the command's arguments."""

    def __init__(
        self, ctx: Any, owner: Composite, label: str, kind: int, geometry: Any, count: int
    ):
        self.geometry = geometry
        self.geometries = ffi.new("VkAccelerationStructureGeometryKHR[1]", [geometry[0]])
        self.info = ffi.new(
            "VkAccelerationStructureBuildGeometryInfoKHR*",
            {
                "sType": vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR,
                "type": kind,
                "flags": vk.VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR,
                "mode": vk.VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR,
                "geometryCount": 1,
                "pGeometries": self.geometries,
            },
        )
        sizes = ffi.new(
            "VkAccelerationStructureBuildSizesInfoKHR*",
            {"sType": vk.VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_SIZES_INFO_KHR},
        )
        counts = ffi.new("uint32_t[1]", [count])
        query = _ext(ctx, "vkGetAccelerationStructureBuildSizesKHR")
        query(
            ctx.device, vk.VK_ACCELERATION_STRUCTURE_BUILD_TYPE_DEVICE_KHR, self.info, counts, sizes
        )
        self.structure = owner._own(
            AccelerationStructure(ctx, label, kind, int(sizes.accelerationStructureSize))
        )
        align = 256  # above any device's minAccelerationStructureScratchOffsetAlignment
        scratch = owner._input(
            Buffer(
                ctx,
                f"{label}-scratch",
                int(sizes.buildScratchSize) + align,
                ("storage", "device-address"),
            )
        )
        base = buffer_address(ctx, scratch)
        self.info.dstAccelerationStructure = self.structure.handle
        self.info.scratchData = {"deviceAddress": (base + align - 1) // align * align}
        self.range = ffi.new(
            "VkAccelerationStructureBuildRangeInfoKHR*",
            {"primitiveCount": count, "primitiveOffset": 0, "firstVertex": 0, "transformOffset": 0},
        )
        self.ranges = ffi.new("VkAccelerationStructureBuildRangeInfoKHR*[1]", [self.range])

    def record(self, cb: Any, command: Any) -> None:
        command(cb, 1, self.info, self.ranges)


class Triangles(Protocol):
    """A mesh as a bottom-level structure reads it."""

    name: str
    positions: np.ndarray  # (V, 3) object space
    indices: np.ndarray  # (T, 3)


@dataclass(frozen=True, eq=False)
class Instance:
    """One object rays can hit: its number (the custom index), its model matrix, its ray
    mask (`vkenv.trace.ray_masks`), and its shape: ``mesh`` (its bottom level shared by
    every instance of the same ``key``), or None for the unit sphere."""

    index: int
    model: np.ndarray
    mask: int
    key: Any
    mesh: Triangles | None


class SceneStructure(Composite):
    """The structures of the hittable ``instances`` (the module docstring); ``tlas`` is
    what the descriptor set names."""

    def __init__(self, ctx: Any, instances: Sequence[Instance]):
        super().__init__()
        self.ctx = ctx
        self._inputs: list[Any] = []  # the builds' inputs and scratch: gone once built
        try:
            self._build(instances)
        except BaseException:
            self.destroy()  # a failed build leaves nothing
            raise
        finally:
            for b in reversed(self._inputs):
                b.destroy()
            self._inputs.clear()

    def _input(self, buffer: Any) -> Any:
        self._inputs.append(buffer)
        return buffer

    def _triangles(self, mesh: Triangles) -> _Build:
        ctx = self.ctx
        v = self._own(
            upload_buffer(
                ctx, f"{mesh.name}-positions", mesh.positions.astype("<f4").tobytes(), INPUT
            )
        )
        i = self._own(
            upload_buffer(
                ctx, f"{mesh.name}-triangles", mesh.indices.astype("<u4").tobytes(), INPUT
            )
        )
        tri = vk.VkAccelerationStructureGeometryTrianglesDataKHR(
            vertexFormat=vk.VK_FORMAT_R32G32B32_SFLOAT,
            vertexData={"deviceAddress": buffer_address(ctx, v)},
            vertexStride=12,
            maxVertex=len(mesh.positions) - 1,
            indexType=vk.VK_INDEX_TYPE_UINT32,
            indexData={"deviceAddress": buffer_address(ctx, i)},
        )
        geometry = _geometry(
            vk.VK_GEOMETRY_TYPE_TRIANGLES_KHR, "triangles", tri, vk.VK_GEOMETRY_OPAQUE_BIT_KHR
        )
        bottom = vk.VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR
        return _Build(ctx, self, f"blas-{mesh.name}", bottom, (geometry[0], tri), len(mesh.indices))

    def _sphere(self) -> _Build:
        ctx = self.ctx
        box = np.array([-1, -1, -1, 1, 1, 1], "<f4").tobytes()
        b = self._input(upload_buffer(ctx, "unit-sphere-box", box, INPUT))
        aabbs = vk.VkAccelerationStructureGeometryAabbsDataKHR(
            data={"deviceAddress": buffer_address(ctx, b)}, stride=24
        )
        geometry = _geometry(vk.VK_GEOMETRY_TYPE_AABBS_KHR, "aabbs", aabbs)
        bottom = vk.VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR
        return _Build(ctx, self, "blas-unit-sphere", bottom, (geometry[0], aabbs), 1)

    def _build(self, instances: Sequence[Instance]) -> None:
        bottoms: dict[Any, _Build] = {}
        rows = []
        for inst in instances:
            if inst.key not in bottoms:
                mesh = inst.mesh
                bottoms[inst.key] = self._sphere() if mesh is None else self._triangles(mesh)
            rec = np.zeros((), INSTANCE)
            rec["transform"] = np.asarray(inst.model, np.float64)[:3, :4].reshape(-1)
            rec["index_mask"] = (inst.index & 0xFFFFFF) | ((inst.mask & 0xFF) << 24)
            rec["offset_flags"] = CULL_DISABLE << 24
            rec["blas"] = bottoms[inst.key].structure.address
            rows.append(rec)
        data = np.array(rows, INSTANCE).tobytes()
        inst = self._input(upload_buffer(self.ctx, "tlas-instances", data, INPUT))
        instances = vk.VkAccelerationStructureGeometryInstancesDataKHR(
            arrayOfPointers=vk.VK_FALSE, data={"deviceAddress": buffer_address(self.ctx, inst)}
        )
        geometry = _geometry(vk.VK_GEOMETRY_TYPE_INSTANCES_KHR, "instances", instances)
        top = _Build(
            self.ctx,
            self,
            "tlas",
            vk.VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR,
            (geometry[0], instances),
            len(rows),
        )
        self.tlas = top.structure.handle
        command = _ext(self.ctx, "vkCmdBuildAccelerationStructuresKHR")

        def record(cb: Any) -> None:
            for b in bottoms.values():
                b.record(cb, command)
            sync.memory(cb, "build", "build-input")  # the top level reads the bottoms
            top.record(cb, command)
            sync.memory(cb, "build", "ray-read")  # the fragment stage's ray queries

        self.ctx.submit("build the scene's acceleration structures", record)
