"""The frame's own blocks, which the passes drawing with the frame's set read: the Frame
block (camera, exposure: written before every frame) and the environment's Capture block
(its box, the prefiltered levels: written when built and for new materials)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..uniforms import CAPTURE_BYTES, FRAME_BYTES, capture_uniforms, frame_uniforms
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
        """The Capture block again: new materials may have made the prefiltered map anew."""
        pre = frame.res.get("prefiltered")
        box = frame.prepared.scene.environment.box
        frame.res["capture"].write(capture_uniforms(box, pre.layout if pre else None))

    def per_frame(self, frame: Any, camera: Any, turn: Any) -> None:
        block = frame_uniforms(
            frame.prepared.scene,
            camera,
            turn,
            sample_pass=frame.sample_pass,
            jitter_pass=frame.jitter_pass,
        )
        frame.res["frame-uniforms"].write(block)
