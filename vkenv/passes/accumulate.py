"""The passes of an averaged picture summed on the device: render.accumulate passes (times
the traced paths' chunks, `vkenv.trace.trace_chunks`) each add the picture they drew into a
running sum that the next pass reads as this one left it (its ``history``), so the host
reads one sum at the end instead of every pass's picture (shaders/glsl/accumulate.comp:
a compensated sum, a pair of vec4s a pixel). Kept only where a picture is averaged."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .base import Access, Item, Pass
from .pixels import PixelProgram
from .resources import RESOURCES, target_size

if TYPE_CHECKING:
    from ..records import Prepared

# The sum's set: frame.glsl's Frame block (the pass's sample index: 0 starts afresh), the
# picture (the readback buffer), the sum.
BINDINGS = (
    (0, "uniform", ("comp",)),
    (6, "storage-buffer", ("comp",)),
    (7, "storage-buffer", ("comp",)),
)


def sum_bytes(prepared: Prepared) -> int:
    """The running sum's bytes, as the plan describes it (`vkenv.passes.resources`)."""
    return RESOURCES["accumulated"].describe(prepared).bytes


class AccumulatePass(Pass):
    """Add the pass's picture (the readback buffer, rgba32f) to the running sum."""

    name = "accumulate"

    def kept(self, prepared: Prepared) -> bool:
        return prepared.averaged > 1

    def uses(self, prepared: Prepared) -> tuple[Access, ...]:
        return (
            Access("frame-uniforms", "uniform"),
            Access("readback", "storage-read"),
            Access("accumulated", "history"),
            Access("accumulated", "storage-write"),
        )

    def items(self, prepared: Prepared) -> list[Item]:
        n = prepared.averaged
        if n <= 1:
            return [Item("accumulated sum", False, "the picture is one pass (not averaged)")]
        w, h = target_size(prepared)
        return [
            Item(
                f"accumulated sum {w}x{h} (compute, storage buffer)",
                True,
                f"the {n} passes' pictures summed on the device, read by the host once",
                sum_bytes(prepared),
            )
        ]

    def build(self, frame: Any) -> None:
        from ..gpu.compute import ComputeProgram
        from ..gpu.resources import Buffer

        ctx = frame.ctx
        program = frame.own(ComputeProgram(ctx, "accumulate.comp", BINDINGS, 8))
        buf = frame.own(
            Buffer(ctx, "accumulated", sum_bytes(frame.prepared), ("storage",), host=True)
        )
        d = program.descriptor_set("accumulate")
        uniforms = frame.res["frame-uniforms"]
        d.write_uniform(0, uniforms, uniforms.size)
        picture = frame.res["readback"]
        d.write_uniform(6, picture, picture.size, "storage-buffer")
        d.write_uniform(7, buf, buf.size, "storage-buffer")
        frame.res["accumulated"] = Accumulated(program, d, buf)

    def records(self, frame: Any) -> list[Any]:
        return frame.res["accumulated"].records(frame.prepared)


class Accumulated(PixelProgram):
    """The sum's program, set and host-visible buffer."""

    def mean(self, passes: int, height: int, width: int) -> np.ndarray:
        """The mean of the ``passes`` pictures summed: (height, width, 4) float32, the
        sum and its compensation added in float64 and divided once."""
        raw = self.buffer.read(np.float32, self.size // 4).reshape(height, width, 2, 4)
        total = raw[:, :, 0].astype(np.float64) + raw[:, :, 1]
        return (total / passes).astype(np.float32)
