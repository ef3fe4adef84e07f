"""A compute program: shader, descriptor layout, pipeline, and the sets it is run with."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

from ..budget import SUBMIT_WORK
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


def dispatch_chunks(
    groups: tuple[int, int, int], per_group: int
) -> Iterator[tuple[tuple[int, int, int], tuple[int, int, int]]]:
    """(base, count) pieces of a dispatch of ``groups`` workgroups, in order, each at most
    `SUBMIT_WORK` // ``per_group`` groups (one at least): whole z slices, else bands of
    rows, else runs of one row."""
    gx, gy, gz = groups
    budget = max(1, SUBMIT_WORK // max(1, per_group))
    slice_groups = gx * gy
    if slice_groups <= budget:
        k = budget // slice_groups
        for z in range(0, gz, k):
            yield (0, 0, z), (gx, gy, min(k, gz - z))
        return
    for z in range(gz):
        if gx <= budget:
            k = budget // gx
            for y in range(0, gy, k):
                yield (0, y, z), (gx, min(k, gy - y), 1)
        else:
            for y in range(gy):
                for x in range(0, gx, budget):
                    yield (x, y, z), (min(budget, gx - x), 1, 1)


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
        self,
        cb: Any,
        dset: DescriptorSet,
        push: bytes,
        groups: tuple[int, int, int],
        base: tuple[int, int, int] = (0, 0, 0),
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
        if base == (0, 0, 0):
            vk.vkCmdDispatch(cb, *groups)
        else:
            vk.vkCmdDispatchBase(cb, *base, *groups)

    def run(
        self,
        what: str,
        dset: DescriptorSet,
        push: bytes,
        groups: tuple[int, int, int],
        per_group: int,
        done: Callable[[int], None] | None = None,
    ) -> None:
        """Dispatch ``groups`` workgroups in bounded submissions (`dispatch_chunks`; a
        group costs ``per_group`` invocation-samples), waiting for each; ``done(groups)``
        after each one (a progress bar)."""
        for base, count in dispatch_chunks(groups, per_group):
            self.ctx.submit(what, lambda cb, b=base, c=count: self.record(cb, dset, push, c, b))
            if done is not None:
                done(count[0] * count[1] * count[2])


class SetsProgram(Composite):
    """A compute program whose pipeline binds the sets of ``set_layouts`` (made by others:
    the frame's set 0, the traced scene's set 1) and then one of its own, of
    ``bindings``; ``constants``: its specialisation constants by id. Recorded by a
    `vkenv.gpu.frame.DispatchRecord` whose ``descriptors`` are every set, in order."""

    def __init__(
        self,
        ctx: Context,
        shader: str,
        set_layouts: tuple[DescriptorSetLayout, ...],
        bindings: tuple,
        push_size: int,
        constants: tuple[int, ...] = (),
    ):
        self.ctx, self.label = ctx, shader
        super().__init__()
        try:
            self.shader = self._own(ShaderModule(ctx, shader))
            self.set_layout = self._own(DescriptorSetLayout(ctx, f"{shader}-set", bindings))
            sets = (*set_layouts, self.set_layout)
            self.layout = self._own(
                PipelineLayout(ctx, f"{shader}-layout", sets, push_size, ("comp",))
            )
            self.pipeline = self._own(ComputePipeline(ctx, self.shader, self.layout, constants))
        except BaseException:
            self.destroy()
            raise

    def descriptor_set(self, label: str) -> DescriptorSet:
        """A new set of its own layout (the last), destroyed with the program."""
        return self._own(DescriptorSet(self.ctx, label, self.set_layout))

    def record(
        self,
        cb: Any,
        sets: tuple[DescriptorSet, ...],
        push: bytes,
        groups: tuple[int, int, int],
        base: tuple[int, int, int] = (0, 0, 0),
    ) -> None:
        point = vk.VK_PIPELINE_BIND_POINT_COMPUTE
        vk.vkCmdBindPipeline(cb, point, self.pipeline.handle)
        handles = [d.set for d in sets]
        vk.vkCmdBindDescriptorSets(cb, point, self.layout.handle, 0, len(handles), handles, 0, None)
        if push:
            vk.vkCmdPushConstants(
                cb, self.layout.handle, self.layout.push_stages, 0, len(push), host_bytes(push)
            )
        vk.vkCmdDispatchBase(cb, *base, *groups)
