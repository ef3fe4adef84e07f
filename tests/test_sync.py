"""Barriers derived from uses (vkenv/gpu/sync.py): the barrier from each level's last use
to the next, none between two reads of the same kind, one a run of levels that share
their last use; a command buffer recorded for many submissions must leave every image it
touched as it found it; and no module but the executor records a barrier or a layout
transition."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from vkenv.gpu import sync
from vkenv.gpu.vk import vk

PACKAGE = Path(__file__).resolve().parent.parent / "vkenv"


class FakeImage:
    def __init__(self, levels: int, use: str):
        self.levels, self.label, self.handle = levels, "fake", None
        self.uses = [use] * levels

    def subresource(self, level: int, levels: int):
        return (level, levels)


@pytest.fixture
def barriers(monkeypatch):
    """The image barriers `sync.use` records, as dicts, in order."""
    made: list[dict] = []
    monkeypatch.setattr(vk, "VkImageMemoryBarrier", lambda **kw: dict(kw))

    def record(cb, src_stage, dst_stage, flags, n_mem, mem, n_buf, buf, n_img, imgs):
        for b in imgs:
            made.append({**b, "src_stage": src_stage, "dst_stage": dst_stage})

    monkeypatch.setattr(vk, "vkCmdPipelineBarrier", record)
    return made


def test_a_read_after_the_same_read_needs_no_barrier(barriers):
    image = FakeImage(4, "sampled")
    sync.use(None, image, "sampled")
    assert barriers == []


def test_one_barrier_a_run_of_levels_from_their_last_use(barriers):
    image = FakeImage(5, "sampled")
    image.uses[3] = "transfer-src"  # level 3 last copied from
    sync.use(None, image, "transfer-dst", 1, 4, discard=True)
    assert [b["subresourceRange"] for b in barriers] == [(1, 2), (3, 1), (4, 1)]
    first, second = barriers[0], barriers[1]
    assert first["oldLayout"] == vk.VK_IMAGE_LAYOUT_UNDEFINED  # discarded
    assert first["newLayout"] == vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL
    assert first["srcAccessMask"] == vk.VK_ACCESS_SHADER_READ_BIT  # waits for the reads
    assert second["srcAccessMask"] == vk.VK_ACCESS_TRANSFER_READ_BIT
    assert second["src_stage"] == vk.VK_PIPELINE_STAGE_TRANSFER_BIT
    assert image.uses == ["sampled", "transfer-dst", "transfer-dst", "transfer-dst", "transfer-dst"]


def test_a_write_after_the_same_write_still_waits_for_it(barriers):
    image = FakeImage(1, "transfer-dst")
    sync.use(None, image, "transfer-dst")
    (b,) = barriers
    assert b["oldLayout"] == b["newLayout"] == vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL
    assert b["srcAccessMask"] == b["dstAccessMask"] == vk.VK_ACCESS_TRANSFER_WRITE_BIT


def test_a_kept_layout_changes_from_the_last_use(barriers):
    image = FakeImage(2, "storage-write")
    sync.use(None, image, "sampled")
    (b,) = barriers
    assert b["oldLayout"] == vk.VK_IMAGE_LAYOUT_GENERAL
    assert b["newLayout"] == vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL
    assert b["src_stage"] == vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT


def test_a_recording_for_many_submissions_must_leave_its_images_as_it_found_them(barriers):
    image = FakeImage(3, "sampled")
    closed = pytest.raises(sync.UnclosedRecordingError, match="fake level 0 as transfer-dst")
    with closed, sync.recording("frame"):
        sync.use(None, image, "transfer-dst", 0, 1, discard=True)
    assert image.uses == ["sampled"] * 3  # never submitted: as found
    with sync.recording("frame"):  # written, then sampled again: closed
        sync.use(None, image, "transfer-dst", discard=True)
        sync.use(None, image, "sampled")
    assert image.uses == ["sampled"] * 3


def test_a_recorded_frame_that_leaves_an_image_changed_is_refused(ctx):
    """On the device: a command buffer recorded once whose last use of a texture is not
    the one it found is refused before it can be submitted, and is not left behind."""
    import numpy as np

    from vkenv.gpu.commands import RecordedCommands
    from vkenv.gpu.texture import Texture

    tex = Texture(ctx, "t", np.zeros((1, 4, 4, 4), np.uint8), "rgba8")
    try:
        assert tex.image.uses == ["sampled"]
        with pytest.raises(sync.UnclosedRecordingError, match="t level 0 as transfer-dst"):
            RecordedCommands(ctx, "frame", lambda cb: sync.use(cb, tex.image, "transfer-dst"))
        assert tex.image.uses == ["sampled"]
    finally:
        tex.destroy()


BARRIERS = re.compile(
    r"vkCmdPipelineBarrier|VkImageMemoryBarrier|VkBufferMemoryBarrier|VkMemoryBarrier|oldLayout"
    r"|VkSubpassDependency"
)


def test_no_module_but_the_executor_records_a_barrier_or_a_transition():
    """commands.py, accel.py, cube.py and probe.py wrote 20 barriers and transitions by
    hand, each naming the layouts on both sides; target.py and gbuffer.py wrote their
    render passes' dependencies (now `sync.pass_dependencies`, from the uses around)."""
    found = {
        str(p.relative_to(PACKAGE)): BARRIERS.findall(p.read_text())
        for p in PACKAGE.rglob("*.py")
        if p.name != "sync.py"
    }
    assert not {k: v for k, v in found.items() if v}


def test_render_pass_dependencies_come_from_the_uses_around_the_pass():
    """A pass's dependencies are made from the use table: what came before is waited for
    and only its writes are made available; what the pass keeps is made visible to the
    use after it."""
    out, into = sync.pass_dependencies(
        ("colour", "depth", "transfer-src"), ("colour", "depth"), ("transfer-src",),
        kept=("colour",),
    )  # fmt: skip
    assert into.srcSubpass == vk.VK_SUBPASS_EXTERNAL and out.dstSubpass == vk.VK_SUBPASS_EXTERNAL
    assert into.srcStageMask & vk.VK_PIPELINE_STAGE_TRANSFER_BIT  # the last frame's copy
    assert into.srcAccessMask == (
        vk.VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | vk.VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT
    )  # a read leaves nothing to make available
    assert into.dstAccessMask & vk.VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT
    assert out.srcStageMask == vk.VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT  # depth not kept
    assert out.srcAccessMask == vk.VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT
    assert (out.dstStageMask, out.dstAccessMask) == (
        vk.VK_PIPELINE_STAGE_TRANSFER_BIT, vk.VK_ACCESS_TRANSFER_READ_BIT
    )  # fmt: skip
    _, after_reads = sync.pass_dependencies(("sampled",), ("colour",), ("sampled",))
    assert after_reads.srcAccessMask == 0
