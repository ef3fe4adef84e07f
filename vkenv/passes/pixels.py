"""A compute pass over the picture's pixels whose buffer the host reads: its program, set
and host-visible buffer, and its records (one dispatch of 8x8 groups over the target,
the program's push block the target's size, then the buffer made visible to the host).
The surfaces' reader and an averaged picture's sum are such passes."""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .resources import target_size

if TYPE_CHECKING:
    from ..records import Prepared

GROUP = 8  # the programs' local size, in x and in y


@dataclass(frozen=True, eq=False)
class PixelProgram:
    """The program, its set and the host-visible buffer it writes."""

    program: Any
    descriptors: Any
    buffer: Any

    @property
    def size(self) -> int:
        return self.buffer.size

    def records(self, prepared: Prepared) -> list[Any]:
        """One dispatch over the picture's target, then the buffer to the host."""
        from ..gpu.frame import DispatchRecord, HostReadRecord

        w, h = target_size(prepared)
        groups = (math.ceil(w / GROUP), math.ceil(h / GROUP), 1)
        push = struct.pack("<2i", w, h)
        return [
            DispatchRecord(self.program, self.descriptors, push, groups),
            HostReadRecord(self.buffer),
        ]
