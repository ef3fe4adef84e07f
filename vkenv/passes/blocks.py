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
    material_records_bytes,
)
from .base import Access, Item, Pass

if TYPE_CHECKING:
    from ..records import Prepared


class FrameBlocksPass(Pass):
    """Write the Frame and Capture blocks and the material records (host-visible buffers
    the frame graph allocates from their descriptions: `vkenv.passes.resources`)."""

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
                material_records_bytes([p.record for p in prepared.objects]),
            ),
        ]

    def build(self, frame: Any) -> None:
        self.update(frame)

    def update(self, frame: Any) -> None:
        """The Capture block and the records again: new materials may have made the
        prefiltered map anew, and have records of their own."""
        pre = frame.res.get("prefiltered")
        box = frame.prepared.scene.environment.box
        frame.res["capture"].write(capture_uniforms(box, pre.layout if pre else None))
        frame.res["material-records"].write(records_of(frame.prepared))

    def per_frame(self, frame: Any, camera: Any, turn: Any) -> None:
        block = frame_uniforms(
            frame.prepared.scene,
            camera,
            turn,
            sample_pass=frame.sample_pass,
            jitter_pass=frame.jitter_pass,
            trace=frame.prepared.trace_counts,
        )
        frame.res["frame-uniforms"].write(block)


def records_of(prepared: Prepared) -> bytes:
    """The material records buffer of ``prepared``'s objects."""
    return material_records([p.record for p in prepared.objects])
