"""A frame as data: pass records (a render pass with its draws, a copy to the readback
buffer, compute dispatches, an image's next use with its barrier) and the one recorder
that turns a list of them into commands. The renderer's frame and the prefilter are both
lists of records.

A new kind of record is a new record type and a branch of `record_passes`; which records
a frame holds and in what order is the passes' (`vkenv.passes`), ordered by what they
declare they use, above this layer; the barriers between records are `vkenv.gpu.sync`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from . import sync
from .commands import copy_image_to_buffer
from .pipelines import DescriptorSet, Pipeline, PipelineLayout
from .resources import Buffer, host_bytes
from .target import RenderTarget
from .vk import vk


@dataclass(frozen=True, eq=False)
class MeshDraw:
    """An indexed triangle mesh: its pipeline, buffers, index count and push block;
    ``descriptors`` its own set 0 (an object reading its dynamic cube map), else the
    pass's; ``layers`` the layers of a layered target it is drawn into (those whose
    face it can be seen in), None for all; ``surface`` and ``material`` the pbr model's
    second vertex buffer and set 2."""

    pipeline: Pipeline
    vertices: Buffer
    indices: Buffer
    count: int
    push: bytes
    descriptors: DescriptorSet | None = None
    layers: tuple[int, ...] | None = None
    surface: Buffer | None = None  # vertex binding 1: uv and tangent (the pbr model)
    material: DescriptorSet | None = None  # set 2: the pbr model's textures


@dataclass(frozen=True, eq=False)
class FullScreenDraw:
    """One triangle covering the screen, made by its vertex shader (the skybox)."""

    pipeline: Pipeline


@dataclass(frozen=True, eq=False)
class RenderPassRecord:
    """Clear ``target``, then draw ``draws`` in order with ``descriptors`` bound at set 0;
    a multisampled target is resolved at the end of the pass. Into a layered target every
    draw is instanced once a layer (`RenderTarget`), into a multiview one drawn once."""

    target: RenderTarget
    clear: tuple[float, ...]  # RGB, or RGBA (alpha 0: a transparent background)
    layout: PipelineLayout
    descriptors: DescriptorSet
    draws: tuple[MeshDraw | FullScreenDraw, ...]
    area: tuple[int, int, int, int] | None = None  # a piece (x0, y0, x1, y1); None: all
    scene: DescriptorSet | None = None  # set 1 of every draw: what traced rays hit


@dataclass(frozen=True, eq=False)
class ReadbackRecord:
    """Copy the target's single-sample colour into its host-visible readback buffer."""

    target: RenderTarget


@dataclass(frozen=True, eq=False)
class DispatchRecord:
    """One compute dispatch of ``program`` (a `ComputeProgram` with one set and push, or a
    `SetsProgram` with every set), of ``groups`` workgroups from ``base``."""

    program: Any
    descriptors: Any
    push: bytes
    groups: tuple[int, int, int]
    base: tuple[int, int, int] = (0, 0, 0)


@dataclass(frozen=True, eq=False)
class SubmitBreak:
    """The records after it go in the next submission (a frame's passes before its render
    pass: `vkenv.framegraph.Frame`), so that a long compute pass cut into pieces answers
    Ctrl-C between them."""


@dataclass(frozen=True, eq=False)
class UseRecord:
    """Use ``image`` (its ``levels`` from ``level``, default all) as ``use`` next
    (`vkenv.gpu.sync.use`: the barrier from its last use; ``discard``: its contents not
    kept)."""

    image: Any
    use: str
    level: int = 0
    levels: int | None = None
    discard: bool = False


@dataclass(frozen=True, eq=False)
class HostReadRecord:
    """Make what ``buffer`` was last written with (as ``after``: a shader's storage
    writes) visible to the host once the submission's fence signals."""

    buffer: Buffer
    after: str = "storage-write"


@dataclass(frozen=True, eq=False)
class BufferUseRecord:
    """Use ``buffer`` as ``use`` next, after its last device use ``last`` (the frame
    graph's: `vkenv.frameuses.buffer_entering`)."""

    buffer: Buffer
    last: str
    use: str


@dataclass(frozen=True, eq=False)
class ProbeUpdateRecord:
    """Copy a six-layer scratch target's picture into the faces of a dynamic cube map,
    then filter its mip chain (`vkenv.gpu.probe.ProbeCube.record_update`)."""

    probe: Any
    scratch: RenderTarget


PassRecord = (
    RenderPassRecord
    | ReadbackRecord
    | DispatchRecord
    | UseRecord
    | HostReadRecord
    | BufferUseRecord
    | ProbeUpdateRecord
    | SubmitBreak
)


def layer_runs(layers: Sequence[int]) -> list[tuple[int, int]]:
    """(first, count) runs of consecutive layers: the instanced draws that cover them."""
    runs: list[list[int]] = []
    for k in sorted(layers):
        if runs and runs[-1][0] + runs[-1][1] == k:
            runs[-1][1] += 1
        else:
            runs.append([k, 1])
    return [(a, n) for a, n in runs]


def _record_render_pass(cb: Any, rp: RenderPassRecord) -> None:
    rp.target.begin(cb, rp.clear, rp.area)
    # a layered target's draws are instanced once a layer; a multiview one's drawn once
    multiview = rp.target.multiview
    instances = 1 if multiview else rp.target.layers
    bound, bound_set = None, None
    if rp.scene is not None:
        scene_sets = [rp.scene.set]
        vk.vkCmdBindDescriptorSets(
            cb, vk.VK_PIPELINE_BIND_POINT_GRAPHICS, rp.layout.handle, 1, 1, scene_sets, 0, None
        )
    for d in rp.draws:
        want = getattr(d, "descriptors", None) or rp.descriptors
        if want is not bound_set:
            sets = [want.set]
            vk.vkCmdBindDescriptorSets(
                cb, vk.VK_PIPELINE_BIND_POINT_GRAPHICS, rp.layout.handle, 0, 1, sets, 0, None
            )
            bound_set = want
        if d.pipeline is not bound:
            vk.vkCmdBindPipeline(cb, vk.VK_PIPELINE_BIND_POINT_GRAPHICS, d.pipeline.handle)
            bound = d.pipeline
        if isinstance(d, FullScreenDraw):
            vk.vkCmdDraw(cb, 3, instances, 0, 0)
            continue
        vk.vkCmdPushConstants(
            cb, rp.layout.handle, rp.layout.push_stages, 0, len(d.push), host_bytes(d.push)
        )
        if d.material is not None:
            material_sets = [d.material.set]
            vk.vkCmdBindDescriptorSets(
                cb, vk.VK_PIPELINE_BIND_POINT_GRAPHICS, rp.layout.handle, 2, 1, material_sets,
                0, None,
            )  # fmt: skip
        buffers, offsets = [d.vertices.handle], [0]
        if d.surface is not None:
            buffers, offsets = [d.vertices.handle, d.surface.handle], [0, 0]
        vk.vkCmdBindVertexBuffers(cb, 0, len(buffers), buffers, offsets)
        vk.vkCmdBindIndexBuffer(cb, d.indices.handle, 0, vk.VK_INDEX_TYPE_UINT32)
        runs = [(0, instances)] if d.layers is None or multiview else layer_runs(d.layers)
        for first, n in runs:  # gl_InstanceIndex counts from first: the layer
            vk.vkCmdDrawIndexed(cb, d.count, n, 0, 0, first)
    rp.target.end(cb)
    rp.target.finished()  # what its render pass left each image as


def record_passes(cb: Any, passes: Sequence[PassRecord]) -> None:
    """Record ``passes`` in order into the command buffer ``cb``."""
    for p in passes:
        if isinstance(p, RenderPassRecord):
            _record_render_pass(cb, p)
        elif isinstance(p, ReadbackRecord):
            copy_image_to_buffer(cb, p.target.color, p.target.readback)
        elif isinstance(p, DispatchRecord):
            p.program.record(cb, p.descriptors, p.push, p.groups, p.base)
        elif isinstance(p, UseRecord):
            sync.use(cb, p.image, p.use, p.level, p.levels, discard=p.discard)
        elif isinstance(p, HostReadRecord):
            sync.buffer(cb, p.buffer, p.after, "host-read")
        elif isinstance(p, BufferUseRecord):
            sync.buffer(cb, p.buffer, p.last, p.use)
        elif isinstance(p, ProbeUpdateRecord):
            p.probe.record_update(cb, p.scratch)
        else:
            raise TypeError(f"not a pass record: {p!r}")


def describe(passes: Sequence[PassRecord]) -> list[str]:
    """One line per pass and draw, for reports and tests."""
    out = []
    for p in passes:
        if isinstance(p, RenderPassRecord):
            band = ""
            if p.area is not None:
                x0, y0, x1, y1 = p.area
                band = f" rows {y0}-{y1}" + (
                    f" columns {x0}-{x1}" if x1 - x0 < p.target.width else ""
                )
            layers = f" {p.target.layers} layers" if p.target.layers > 1 else ""
            layers += " multiview" if p.target.multiview else ""
            out.append(f"render pass {p.target.color_format} x{p.target.samples}{band}{layers}")
            for d in p.draws:
                kind = "full-screen" if isinstance(d, FullScreenDraw) else f"mesh {d.count}"
                if getattr(d, "layers", None) is not None and not p.target.multiview:
                    kind += f" layers {','.join(map(str, d.layers))}"
                out.append(f"  draw {kind}: {d.pipeline.key.fragment} {d.pipeline.key.constants}")
        elif isinstance(p, ReadbackRecord):
            out.append("copy colour -> readback")
        elif isinstance(p, UseRecord):
            out.append(f"use {p.image.label} as {p.use}")
        elif isinstance(p, HostReadRecord):
            out.append(f"{p.buffer.label} -> host")
        elif isinstance(p, BufferUseRecord):
            out.append(f"use {p.buffer.label} as {p.use} after {p.last}")
        elif isinstance(p, ProbeUpdateRecord):
            out.append(f"copy 6 layers -> {p.probe.label} faces + mip chain")
        elif isinstance(p, SubmitBreak):
            out.append("(next submission)")
        else:
            at = f" from {p.base}" if p.base != (0, 0, 0) else ""
            out.append(f"dispatch {p.program.label} {p.groups}{at}")
    return out
