"""A compute program: shader, descriptor layout, pipeline, and the sets it is run with."""

from __future__ import annotations

from typing import Any

from .context import Context
from .pipelines import (
    ComputePipeline,
    DescriptorSet,
    DescriptorSetLayout,
    PipelineLayout,
    ShaderModule,
)
from .resources import Composite, host_bytes
from .vk import vk


class ComputeProgram(Composite):
    """``bindings`` as for `DescriptorSetLayout`; ``push_size`` bytes of push constants."""

    def __init__(self, ctx: Context, shader: str, bindings: tuple, push_size: int):
        self.ctx, self.label = ctx, shader
        super().__init__()
        try:
            self.shader = self._own(ShaderModule(ctx, shader))
            self.set_layout = self._own(DescriptorSetLayout(ctx, f"{shader}-set", bindings))
            self.layout = self._own(
                PipelineLayout(ctx, f"{shader}-layout", self.set_layout, push_size, ("comp",))
            )
            self.pipeline = self._own(ComputePipeline(ctx, self.shader, self.layout))
        except BaseException:
            self.destroy()
            raise

    def descriptor_set(self, label: str, owned: bool = True) -> DescriptorSet:
        """A new descriptor set of this program's layout, destroyed with the program, or by
        the caller when not ``owned`` (sets made for one dispatch)."""
        dset = DescriptorSet(self.ctx, label, self.set_layout)
        return self._own(dset) if owned else dset

    def record(
        self, cb: Any, dset: DescriptorSet, push: bytes, groups: tuple[int, int, int]
    ) -> None:
        vk.vkCmdBindPipeline(cb, vk.VK_PIPELINE_BIND_POINT_COMPUTE, self.pipeline.handle)
        sets = [dset.set]
        vk.vkCmdBindDescriptorSets(
            cb, vk.VK_PIPELINE_BIND_POINT_COMPUTE, self.layout.handle, 0, 1, sets, 0, None
        )
        if push:
            vk.vkCmdPushConstants(
                cb, self.layout.handle, self.layout.push_stages, 0, len(push), host_bytes(push)
            )
        vk.vkCmdDispatch(cb, *groups)
