"""Synchronisation derived from uses, the frame graph's executor on the device: the one
module that records a pipeline barrier or an image layout transition.

Every image level remembers its last use as recorded (``Image.uses``); `use` names the
next one and records the barrier between the two: the layout change, the accesses and
stages to wait for (the last use's) and to block (the next one's). A read after a read of
the same kind needs none. Render passes change their attachments' layouts themselves,
with the dependencies `pass_dependencies` derives from the uses around them (one set a
target, as compatible render passes need: `vkenv.gpu.target`); `after_render_pass`
records what they leave. Buffers and
acceleration structures are synchronised by `memory` (a global barrier between two uses).

A command buffer recorded once and submitted many times (`vkenv.gpu.commands.
RecordedCommands`) must leave every image it touches in the use it found it in, or its
second submission would start from a layout its barriers do not expect: `recording`
checks that when it ends. The uses are the frame graph's (`vkenv.passes.base.USES`);
here each is what Vulkan needs of it.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from .vk import vk


@dataclass(frozen=True)
class State:
    """What a use means to Vulkan: the image layout it needs, the accesses it makes and
    the pipeline stages that make them; ``writes``: it writes (a barrier is needed even
    before the same use again)."""

    layout: int
    access: int
    stages: int
    writes: bool


_SHADERS = (
    vk.VK_PIPELINE_STAGE_VERTEX_SHADER_BIT
    | vk.VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT
    | vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT
)
_AS_READ = vk.VK_ACCESS_ACCELERATION_STRUCTURE_READ_BIT_KHR
STATES: dict[str, State] = {
    "undefined": State(
        vk.VK_IMAGE_LAYOUT_UNDEFINED, 0, vk.VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, False
    ),
    "sampled": State(
        vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, vk.VK_ACCESS_SHADER_READ_BIT, _SHADERS, False
    ),
    "storage-write": State(
        vk.VK_IMAGE_LAYOUT_GENERAL,
        vk.VK_ACCESS_SHADER_WRITE_BIT | vk.VK_ACCESS_SHADER_READ_BIT,
        vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
        True,
    ),
    "storage-read": State(
        vk.VK_IMAGE_LAYOUT_GENERAL,
        vk.VK_ACCESS_SHADER_READ_BIT,
        vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
        False,
    ),
    "transfer-src": State(
        vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
        vk.VK_ACCESS_TRANSFER_READ_BIT,
        vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
        False,
    ),
    "transfer-dst": State(
        vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
        vk.VK_ACCESS_TRANSFER_WRITE_BIT,
        vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
        True,
    ),
    "colour": State(
        vk.VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
        vk.VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | vk.VK_ACCESS_COLOR_ATTACHMENT_READ_BIT,
        vk.VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
        True,
    ),
    "depth": State(
        vk.VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
        vk.VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT
        | vk.VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_READ_BIT,
        vk.VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT
        | vk.VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT,
        True,
    ),
    # buffers and acceleration structures (no layout)
    "host-read": State(0, vk.VK_ACCESS_HOST_READ_BIT, vk.VK_PIPELINE_STAGE_HOST_BIT, False),
    "transfer-write": State(
        0, vk.VK_ACCESS_TRANSFER_WRITE_BIT, vk.VK_PIPELINE_STAGE_TRANSFER_BIT, True
    ),
    "build": State(
        0,
        vk.VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR,
        vk.VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR,
        True,
    ),
    "build-input": State(
        0, _AS_READ, vk.VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR, False
    ),
    "ray-read": State(0, _AS_READ, vk.VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT, False),
}

# The images touched by the recording under way on this thread (`recording`): each with
# its uses as found.
_LOCAL = threading.local()


def _note(image: Any) -> None:
    touched = getattr(_LOCAL, "touched", None)
    if touched is not None and id(image) not in touched:
        touched[id(image)] = (image, list(image.uses))


def use(
    cb: Any,
    image: Any,
    name: str,
    level: int = 0,
    levels: int | None = None,
    *,
    discard: bool = False,
) -> None:
    """Record that levels ``level``.. (``levels`` of them, default all) of ``image`` are
    used as ``name`` next, with the barrier from each level's last use (one barrier a run
    of levels that share it). ``discard``: their contents are not kept (the layout
    changes from undefined; the barrier still waits for the last use to end)."""
    _note(image)
    new = STATES[name]
    count = image.levels - level if levels is None else levels
    runs: list[list[Any]] = []  # [first level, count, last use]
    for k in range(level, level + count):
        last = image.uses[k]
        if last == name and not new.writes:
            continue  # a read after the same read: nothing to wait for
        if runs and runs[-1][2] == last and runs[-1][0] + runs[-1][1] == k:
            runs[-1][1] += 1
        else:
            runs.append([k, 1, last])
        image.uses[k] = name
    for first, n, last in runs:
        old = STATES[last]
        barrier = vk.VkImageMemoryBarrier(
            srcAccessMask=old.access,  # what the last use did, made visible
            dstAccessMask=new.access,
            oldLayout=vk.VK_IMAGE_LAYOUT_UNDEFINED if discard else old.layout,
            newLayout=new.layout,
            srcQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
            dstQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
            image=image.handle,
            subresourceRange=image.subresource(first, n),
        )
        barriers = [barrier]
        vk.vkCmdPipelineBarrier(cb, old.stages, new.stages, 0, 0, None, 0, None, 1, barriers)


def layout(name: str) -> int:
    """The image layout use ``name`` needs (what a copy or blit command names)."""
    return STATES[name].layout


def after_render_pass(image: Any, name: str) -> None:
    """A render pass left every level of ``image`` in use ``name``'s layout (its final
    layout; its subpass dependencies made its writes visible to that use)."""
    _note(image)
    image.uses[:] = [name] * image.levels


# The access bits that write: what a dependency makes available (a read leaves nothing to
# make visible, only an end to wait for).
_WRITE_BITS = (
    vk.VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT
    | vk.VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT
    | vk.VK_ACCESS_SHADER_WRITE_BIT
    | vk.VK_ACCESS_TRANSFER_WRITE_BIT
    | vk.VK_ACCESS_HOST_WRITE_BIT
    | vk.VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR
)


def _stages(uses: tuple[str, ...]) -> int:
    out = 0
    for u in uses:
        out |= STATES[u].stages
    return out


def _access(uses: tuple[str, ...], writes_only: bool = False) -> int:
    out = 0
    for u in uses:
        out |= STATES[u].access
    return out & _WRITE_BITS if writes_only else out


def pass_dependencies(
    before: tuple[str, ...],
    during: tuple[str, ...],
    after: tuple[str, ...],
    kept: tuple[str, ...] | None = None,
) -> list[Any]:
    """A render pass's external dependencies, from the uses around it: the uses its
    attachments may have had ``before`` it (the last frame's, an earlier band's) end,
    and what they wrote is made visible, before its own uses ``during`` it; what it
    writes of ``kept`` (all of ``during`` by default) is made visible to the uses
    ``after`` it. The passes drawn into one target take one set, as compatible render
    passes need the same dependencies."""
    kept = during if kept is None else kept
    into = vk.VkSubpassDependency(
        srcSubpass=vk.VK_SUBPASS_EXTERNAL,
        dstSubpass=0,
        srcStageMask=_stages(before),
        dstStageMask=_stages(during),
        srcAccessMask=_access(before, writes_only=True),
        dstAccessMask=_access(during),
    )
    out = vk.VkSubpassDependency(
        srcSubpass=0,
        dstSubpass=vk.VK_SUBPASS_EXTERNAL,
        srcStageMask=_stages(kept),
        dstStageMask=_stages(after),
        srcAccessMask=_access(kept, writes_only=True),
        dstAccessMask=_access(after),
    )
    return [out, into]


def memory(cb: Any, last: str, next_use: str) -> None:
    """A global memory barrier between two uses of buffers or acceleration structures:
    the accesses of ``last`` are made visible to those of ``next_use``."""
    old, new = STATES[last], STATES[next_use]
    barrier = vk.VkMemoryBarrier(srcAccessMask=old.access, dstAccessMask=new.access)
    barriers = [barrier]
    vk.vkCmdPipelineBarrier(cb, old.stages, new.stages, 0, 1, barriers, 0, None, 0, None)


def buffer(cb: Any, buf: Any, last: str, next_use: str) -> None:
    """A barrier on ``buf`` alone between two uses (a copy read back by the host)."""
    old, new = STATES[last], STATES[next_use]
    barrier = vk.VkBufferMemoryBarrier(
        srcAccessMask=old.access,
        dstAccessMask=new.access,
        srcQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
        dstQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
        buffer=buf.handle,
        offset=0,
        size=buf.size,
    )
    barriers = [barrier]
    vk.vkCmdPipelineBarrier(cb, old.stages, new.stages, 0, 0, None, 1, barriers, 0, None)


class UnclosedRecordingError(RuntimeError):
    """A recording meant for many submissions left an image in another use than it found."""


@contextmanager
def recording(label: str) -> Iterator[None]:
    """While a command buffer meant for many submissions is recorded: when it ends, every
    image it touched must be back in the uses it was found in (`UnclosedRecordingError`
    names the image and the level)."""
    outer = getattr(_LOCAL, "touched", None)
    _LOCAL.touched = touched = {}
    try:
        yield
        for image, found in touched.values():
            for k, (was, now) in enumerate(zip(found, image.uses, strict=True)):
                if was != now:
                    raise UnclosedRecordingError(
                        f"{label}: leaves {image.label} level {k} as {now}, found as {was}: "
                        "a second submission would start from a layout its barriers do not "
                        "expect"
                    )
    except BaseException:  # never submitted: the images are as they were found
        for image, found in touched.values():
            image.uses[:] = found
        raise
    finally:
        _LOCAL.touched = outer
        if outer is not None:
            for key, value in touched.items():
                outer.setdefault(key, value)
