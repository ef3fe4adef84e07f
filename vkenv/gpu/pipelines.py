"""Shader modules from the committed SPIR-V, descriptor layouts and sets, and pipelines.

Pipelines are cached by their description (`GraphicsKey`), so a renderer that draws the
same material twice, or many frames, builds each variant once.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import GpuError
from .context import Context
from .formats import SAMPLE_COUNTS
from .resources import Handle
from .vk import call, ffi, vk

STAGES = {
    "vert": vk.VK_SHADER_STAGE_VERTEX_BIT,
    "frag": vk.VK_SHADER_STAGE_FRAGMENT_BIT,
    "comp": vk.VK_SHADER_STAGE_COMPUTE_BIT,
}
DESCRIPTOR_TYPES = {
    "uniform": vk.VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,
    "sampler": vk.VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
    "storage-image": vk.VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,
    "storage-buffer": vk.VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
    "acceleration-structure": vk.VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR,
}


def spv_dir() -> Path:
    """``vkenv/_spv`` in an installed wheel, else ``shaders/spv`` of the checkout."""
    here = Path(__file__).resolve().parent.parent
    packaged = here / "_spv"
    return packaged if packaged.is_dir() else here.parent / "shaders" / "spv"


def load_spirv(name: str) -> bytes:
    path = spv_dir() / f"{name}.spv"
    try:
        code = path.read_bytes()
    except FileNotFoundError:
        raise GpuError(f"{path}: compiled shader missing; run tools/compile_shaders.py") from None
    if len(code) % 4 or code[:4] != struct.pack("<I", 0x07230203):
        raise GpuError(f"{path}: not a SPIR-V module")
    return code


class ShaderModule(Handle):
    kind = "ShaderModule"

    def __init__(self, ctx: Context, name: str):
        self.code = load_spirv(name)  # held: pCode does not keep its bytes alive
        info = vk.VkShaderModuleCreateInfo(codeSize=len(self.code), pCode=self.code)
        handle = call(
            f"vkCreateShaderModule ({name})", vk.vkCreateShaderModule, ctx.device, info, None
        )
        super().__init__(ctx, name, handle, vk.vkDestroyShaderModule)


class DescriptorSetLayout(Handle):
    """``bindings``: (binding, descriptor type name, stage names) triples."""

    kind = "DescriptorSetLayout"

    def __init__(self, ctx: Context, label: str, bindings: tuple[tuple[int, str, tuple], ...]):
        self.bindings = bindings
        items = [
            vk.VkDescriptorSetLayoutBinding(
                binding=b,
                descriptorType=DESCRIPTOR_TYPES[t],
                descriptorCount=1,
                stageFlags=_stages(stages),
            )
            for b, t, stages in bindings
        ]
        info = vk.VkDescriptorSetLayoutCreateInfo(pBindings=items)
        handle = call(
            f"vkCreateDescriptorSetLayout ({label})",
            vk.vkCreateDescriptorSetLayout,
            ctx.device,
            info,
            None,
        )
        super().__init__(ctx, label, handle, vk.vkDestroyDescriptorSetLayout)


def _stages(names: tuple[str, ...]) -> int:
    out = 0
    for n in names:
        out |= STAGES[n]
    return out


class PipelineLayout(Handle):
    kind = "PipelineLayout"

    def __init__(
        self,
        ctx: Context,
        label: str,
        set_layout: DescriptorSetLayout | tuple[DescriptorSetLayout, ...],
        push_size: int = 0,
        push_stages: tuple[str, ...] = (),
    ):
        """``set_layout``: set 0's layout, or the layouts of sets 0, 1, ... in order."""
        sets = set_layout if isinstance(set_layout, tuple) else (set_layout,)
        layouts = [s.handle for s in sets]
        ranges = (
            [vk.VkPushConstantRange(stageFlags=_stages(push_stages), offset=0, size=push_size)]
            if push_size
            else []
        )
        info = vk.VkPipelineLayoutCreateInfo(pSetLayouts=layouts, pPushConstantRanges=ranges)
        handle = call(
            f"vkCreatePipelineLayout ({label})", vk.vkCreatePipelineLayout, ctx.device, info, None
        )
        super().__init__(ctx, label, handle, vk.vkDestroyPipelineLayout)
        self.push_stages = _stages(push_stages)


class DescriptorSet(Handle):
    """One descriptor set in a pool of its own (sets here are few and long-lived)."""

    kind = "DescriptorSet"

    def __init__(self, ctx: Context, label: str, layout: DescriptorSetLayout):
        counts: dict[str, int] = {}
        for _, t, _ in layout.bindings:
            counts[t] = counts.get(t, 0) + 1
        sizes = [
            vk.VkDescriptorPoolSize(type=DESCRIPTOR_TYPES[t], descriptorCount=n)
            for t, n in counts.items()
        ]
        info = vk.VkDescriptorPoolCreateInfo(maxSets=1, pPoolSizes=sizes)
        pool = call(
            f"vkCreateDescriptorPool ({label})", vk.vkCreateDescriptorPool, ctx.device, info, None
        )
        super().__init__(ctx, label, pool, vk.vkDestroyDescriptorPool)
        layouts = [layout.handle]
        alloc = vk.VkDescriptorSetAllocateInfo(descriptorPool=pool, pSetLayouts=layouts)
        self.set = call(
            f"vkAllocateDescriptorSets ({label})", vk.vkAllocateDescriptorSets, ctx.device, alloc
        )[0]

    def write_uniform(self, binding: int, buffer: Any, size: int, kind: str = "uniform") -> None:
        """Point ``binding`` at ``buffer`` (``kind`` uniform or storage-buffer)."""
        info = vk.VkDescriptorBufferInfo(buffer=buffer.handle, offset=0, range=size)
        infos = [info]
        self._write(
            vk.VkWriteDescriptorSet(
                dstSet=self.set,
                dstBinding=binding,
                descriptorCount=1,
                descriptorType=DESCRIPTOR_TYPES[kind],
                pBufferInfo=infos,
            ),
            infos,
        )

    def write_acceleration_structure(self, binding: int, structure: Any) -> None:
        """Point ``binding`` at the acceleration structure ``structure`` (a handle)."""
        handles = ffi.new("VkAccelerationStructureKHR[1]", [structure])
        info = vk.VkWriteDescriptorSetAccelerationStructureKHR(
            accelerationStructureCount=1, pAccelerationStructures=handles
        )
        self._write(
            vk.VkWriteDescriptorSet(
                dstSet=self.set,
                dstBinding=binding,
                descriptorCount=1,
                descriptorType=DESCRIPTOR_TYPES["acceleration-structure"],
                pNext=info,
            ),
            (info, handles),
        )

    def write_image(
        self,
        binding: int,
        view: Any,
        sampler: Any = None,
        layout: int = vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
    ) -> None:
        kind = "sampler" if sampler is not None else "storage-image"
        info = vk.VkDescriptorImageInfo(
            sampler=sampler.handle if sampler else None, imageView=view, imageLayout=layout
        )
        infos = [info]
        self._write(
            vk.VkWriteDescriptorSet(
                dstSet=self.set,
                dstBinding=binding,
                descriptorCount=1,
                descriptorType=DESCRIPTOR_TYPES[kind],
                pImageInfo=infos,
            ),
            infos,
        )

    def _write(self, write: Any, _keep: list) -> None:
        writes = [write]
        vk.vkUpdateDescriptorSets(self.ctx.device, 1, writes, 0, None)


def _specialization(constants: tuple[int, ...]) -> tuple[Any, list]:
    """Specialization info for int constants with ids 0, 1, ...; and what it points to."""
    if not constants:
        return None, []
    entries = [
        vk.VkSpecializationMapEntry(constantID=i, offset=4 * i, size=4)
        for i in range(len(constants))
    ]
    data = struct.pack(f"<{len(constants)}i", *constants)
    pdata = ffi.from_buffer(data)  # void* fields take cffi data, not bytes
    info = vk.VkSpecializationInfo(pMapEntries=entries, dataSize=len(data), pData=pdata)
    return info, [entries, data, pdata]


@dataclass(frozen=True)
class GraphicsKey:
    """Everything that makes one graphics pipeline different from another."""

    vertex: str
    fragment: str
    constants: tuple[int, ...]
    color_format: str
    samples: int
    vertex_input: bool
    cull_back: bool
    depth_test: bool
    depth_write: bool
    surface: bool = False  # a second vertex buffer: uv and tangent (reflect.pbr.vert)
    outputs: int = 1  # colour attachments written (the surfaces' target: two)
    clockwise: bool = False  # front faces wound clockwise (a mirroring model matrix)


class Pipeline(Handle):
    kind = "Pipeline"

    def _describe(self) -> str:
        return str(self.key)


def _vertex_input(key: GraphicsKey) -> tuple[Any, list]:
    """Interleaved position and normal, 24 bytes a vertex (and, for the pbr model, uv
    and tangent from a second buffer, 24 bytes a vertex), or no vertex input at all (the
    full-screen triangle). Returns the state and what must outlive it."""
    if key.vertex_input:
        bindings = [
            vk.VkVertexInputBindingDescription(
                binding=0, stride=24, inputRate=vk.VK_VERTEX_INPUT_RATE_VERTEX
            )
        ]
        attributes = [
            vk.VkVertexInputAttributeDescription(
                location=0, binding=0, offset=0, format=vk.VK_FORMAT_R32G32B32_SFLOAT
            ),
            vk.VkVertexInputAttributeDescription(
                location=1, binding=0, offset=12, format=vk.VK_FORMAT_R32G32B32_SFLOAT
            ),
        ]
        if key.surface:
            bindings.append(
                vk.VkVertexInputBindingDescription(
                    binding=1, stride=24, inputRate=vk.VK_VERTEX_INPUT_RATE_VERTEX
                )
            )
            attributes += [
                vk.VkVertexInputAttributeDescription(
                    location=2, binding=1, offset=0, format=vk.VK_FORMAT_R32G32_SFLOAT
                ),
                vk.VkVertexInputAttributeDescription(
                    location=3, binding=1, offset=8, format=vk.VK_FORMAT_R32G32B32A32_SFLOAT
                ),
            ]
    else:
        bindings, attributes = [], []
    state = vk.VkPipelineVertexInputStateCreateInfo(
        pVertexBindingDescriptions=bindings, pVertexAttributeDescriptions=attributes
    )
    return state, [bindings, attributes]


def _raster_states(key: GraphicsKey) -> dict[str, Any]:
    """Rasterisation, multisampling and depth state of ``key``."""
    return {
        "pRasterizationState": vk.VkPipelineRasterizationStateCreateInfo(
            polygonMode=vk.VK_POLYGON_MODE_FILL,
            cullMode=vk.VK_CULL_MODE_BACK_BIT if key.cull_back else vk.VK_CULL_MODE_NONE,
            # The projection's y flip and Vulkan's y-down framebuffer cancel out: triangles
            # counter-clockwise seen from outside stay counter-clockwise, unless the model
            # matrix mirrors them (gl_FrontFacing and the culled side follow the key).
            frontFace=(
                vk.VK_FRONT_FACE_CLOCKWISE if key.clockwise else vk.VK_FRONT_FACE_COUNTER_CLOCKWISE
            ),
            lineWidth=1.0,
        ),
        "pMultisampleState": vk.VkPipelineMultisampleStateCreateInfo(
            rasterizationSamples=SAMPLE_COUNTS[key.samples]
        ),
        # Reversed depth: cleared to 0 (far), nearer fragments have greater depth.
        "pDepthStencilState": vk.VkPipelineDepthStencilStateCreateInfo(
            depthTestEnable=key.depth_test,
            depthWriteEnable=key.depth_write,
            depthCompareOp=vk.VK_COMPARE_OP_GREATER_OR_EQUAL,
        ),
    }


class GraphicsPipeline(Pipeline):
    def __init__(
        self,
        ctx: Context,
        key: GraphicsKey,
        layout: PipelineLayout,
        render_pass: Any,
        modules: dict[str, ShaderModule],
    ):
        self.key = key
        # Every struct is held in a local until vkCreateGraphicsPipelines returns: the
        # bindings copy a list of structs, but keep nothing the structs point to alive.
        spec, _spec_keep = _specialization(key.constants)
        stages = [
            vk.VkPipelineShaderStageCreateInfo(
                stage=STAGES[stage],
                module=modules[name].handle,
                pName="main",
                pSpecializationInfo=spec,
            )
            for stage, name in (("vert", key.vertex), ("frag", key.fragment))
        ]
        vertex_input, _vertex_keep = _vertex_input(key)
        assembly = vk.VkPipelineInputAssemblyStateCreateInfo(
            topology=vk.VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST
        )
        viewport_state = vk.VkPipelineViewportStateCreateInfo(viewportCount=1, scissorCount=1)
        raster = _raster_states(key)
        blend_attachments = [
            vk.VkPipelineColorBlendAttachmentState(blendEnable=vk.VK_FALSE, colorWriteMask=0xF)
            for _ in range(key.outputs)
        ]
        blend = vk.VkPipelineColorBlendStateCreateInfo(pAttachments=blend_attachments)
        dynamic_states = [vk.VK_DYNAMIC_STATE_VIEWPORT, vk.VK_DYNAMIC_STATE_SCISSOR]
        dynamic = vk.VkPipelineDynamicStateCreateInfo(pDynamicStates=dynamic_states)
        info = vk.VkGraphicsPipelineCreateInfo(
            pStages=stages,
            pVertexInputState=vertex_input,
            pInputAssemblyState=assembly,
            pViewportState=viewport_state,
            pColorBlendState=blend,
            pDynamicState=dynamic,
            layout=layout.handle,
            renderPass=render_pass,
            subpass=0,
            **raster,
        )
        infos = [info]
        label = f"{key.vertex}+{key.fragment}{list(key.constants)}"
        handle = call(
            f"vkCreateGraphicsPipelines ({label})",
            vk.vkCreateGraphicsPipelines,
            ctx.device,
            None,
            1,
            infos,
            None,
        )[0]
        super().__init__(ctx, label, handle, vk.vkDestroyPipeline)


# VK_PIPELINE_CREATE_DISPATCH_BASE_BIT (core 1.1): the bindings define its alias as None
PIPELINE_CREATE_DISPATCH_BASE = 0x10


class ComputePipeline(Pipeline):
    def __init__(
        self,
        ctx: Context,
        shader: ShaderModule,
        layout: PipelineLayout,
        constants: tuple[int, ...] = (),
    ):
        self.key = (shader.label, constants)
        spec, _spec_keep = _specialization(constants)
        stage = vk.VkPipelineShaderStageCreateInfo(
            stage=STAGES["comp"], module=shader.handle, pName="main", pSpecializationInfo=spec
        )
        # dispatch base: long work is split into bounded submissions (compute.dispatch_chunks)
        info = vk.VkComputePipelineCreateInfo(
            flags=PIPELINE_CREATE_DISPATCH_BASE, stage=stage, layout=layout.handle
        )
        infos = [info]
        handle = call(
            f"vkCreateComputePipelines ({shader.label})",
            vk.vkCreateComputePipelines,
            ctx.device,
            None,
            1,
            infos,
            None,
        )[0]
        super().__init__(ctx, shader.label, handle, vk.vkDestroyPipeline)
