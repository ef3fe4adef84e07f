"""The frame's own blocks, which the passes drawing with the frame's set read: the Frame
block (camera, exposure: written before every frame), the environment's Capture block
(its box, the prefiltered levels) and every object's material record (a storage buffer,
material_records.glsl), both written when built and for new materials."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..uniforms import (
    CAPTURE_BYTES,
    FRAME_BYTES,
    capture_uniforms,
    frame_uniforms,
    material_records,
)
from .base import Access, Item, Pass

if TYPE_CHECKING:
    from ..records import Prepared


class FrameBlocksPass(Pass):
    """Make the Frame and Capture blocks (host-visible uniform buffers) and write them."""

    name = "frame blocks"
    stage = "build"

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        return (
            Access("prefiltered", "host-read"),  # the levels it holds
            Access("frame-uniforms", "host-write"),
            Access("capture", "host-write"),
            Access("material-records", "host-write"),
        )

    def items(self, prepared: Prepared) -> list[Item]:
        return [
            Item("frame uniforms", True, "camera matrices and exposure", FRAME_BYTES),
            Item(
                "environment capture block",
                True,
                "its box and capture point (zeros: distant), its prefiltered levels",
                CAPTURE_BYTES,
            ),
            Item(
                "material records (storage buffer)",
                True,
                "each object's material as its model packs it",
                len(records_of(prepared)),
            ),
        ]

    def build(self, frame: Any) -> None:
        from ..gpu.resources import Buffer

        ctx = frame.ctx
        frame.res["frame-uniforms"] = frame.own(
            Buffer(ctx, "frame-uniforms", FRAME_BYTES, ("uniform",), host=True)
        )
        frame.res["capture"] = frame.own(
            Buffer(ctx, "environment-capture", CAPTURE_BYTES, ("uniform",), host=True)
        )
        self.update(frame)

    def update(self, frame: Any) -> None:
        """The Capture block and the records again: new materials may have made the
        prefiltered map anew, and their records (the buffer made anew where they grew)."""
        from ..gpu.resources import Buffer

        pre = frame.res.get("prefiltered")
        box = frame.prepared.scene.environment.box
        frame.res["capture"].write(capture_uniforms(box, pre.layout if pre else None))
        data = records_of(frame.prepared)
        old = frame.res.get("material-records")
        if old is None or old.size < len(data):
            if old is not None:
                frame.ctx.wait_idle()  # no recorded frame reads the old records any more
                frame.drop(old)
            old = frame.own(Buffer(frame.ctx, "materials", len(data), ("storage",), host=True))
            frame.res["material-records"] = old
        old.write(data)

    def per_frame(self, frame: Any, camera: Any, turn: Any) -> None:
        block = frame_uniforms(
            frame.prepared.scene,
            camera,
            turn,
            sample_pass=frame.sample_pass,
            jitter_pass=frame.jitter_pass,
        )
        frame.res["frame-uniforms"].write(block)


def records_of(prepared: Prepared) -> bytes:
    """The material records buffer of ``prepared``'s objects."""
    return material_records([p.record for p in prepared.objects])
