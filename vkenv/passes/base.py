"""A pass: one step of building or drawing a frame, as an object that says what it reads
and writes, whether the scene keeps it, what it costs (its plan items) and what it records.

The frame is the kept passes in an order their declared resources allow (`order`): a pass
comes after every kept pass that writes what it reads. The plan's items are the passes'
items, one list, so what `vkenv plan` prints is what the renderer builds.

Passes are pure here: their ``build`` and ``records`` take the renderer's `Frame`
(`vkenv.framegraph`), which holds the device, and import the GPU layer only when called, so
``import vkenv`` and `vkenv plan` need no Vulkan loader.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from ..records import Item

if TYPE_CHECKING:
    from ..records import Prepared

# The resources passes name (images and buffers the frame holds):
#   environment  the environment's cube map with its mip chain
#   prefiltered  the GGX-prefiltered map (and the bright sources split off it)
#   light-list   the bright sources evaluated per pixel (a storage buffer)
#   probe-maps   the objects' dynamic cube maps, every round
#   scene-rays   what traced rays find their hits in: the scene's triangles, objects and
#                BVH or acceleration structures
#   surface-maps the pbr objects' textures, the split-sum table and the irradiance cube
#   colour       the picture's colour target (resolved, when multisampled)
#   depth        the picture's depth buffer
#   readback     the host-visible copy of the picture
RESOURCES = (
    "environment",
    "prefiltered",
    "light-list",
    "probe-maps",
    "scene-rays",
    "surface-maps",
    "colour",
    "depth",
    "readback",
)


class Pass:
    """One pass. ``stage`` is "build" (run once when the renderer is made, and again
    where new materials need it: `update`) or "frame" (recorded, submitted every frame).
    A "frame" pass that ``draws`` contributes draws to the render pass of its target;
    consecutive drawing passes share one render pass."""

    name = ""
    stage = "frame"
    draws = False

    def kept(self, prepared: Prepared) -> bool:
        """Whether the scene needs this pass (its items say why, either way)."""
        return True

    def reads(self, prepared: Prepared) -> tuple[str, ...]:
        return ()

    def writes(self, prepared: Prepared) -> tuple[str, ...]:
        return ()

    def items(self, prepared: Prepared) -> list[Item]:
        """Its lines of the plan: what it makes, or why it is left out."""
        raise NotImplementedError(f"pass {self.name!r} lists no plan items")

    def check(self, frame: Any) -> None:
        """Refuse, before anything is allocated, what the device cannot do."""

    def build(self, frame: Any) -> None:
        """Make its resources on the device (into ``frame.res``)."""

    def update(self, frame: Any) -> None:
        """The scene's materials changed (``frame.prepared`` is the new record): remake
        what depends on them."""

    def records(self, frame: Any) -> list[Any]:
        """Its pass records (`vkenv.gpu.frame`), for a "frame" pass that does not draw."""
        return []

    def draw_list(self, frame: Any) -> list[Any]:
        """Its draws, for a drawing pass."""
        return []

    def per_frame(self, frame: Any, camera: Any, turn: Any) -> None:
        """Write what changes with the camera (uniform blocks) before a frame is submitted."""

    def clear(self, prepared: Prepared) -> tuple[float, ...] | None:
        """The colour a drawing pass that opens the render pass clears its target to."""
        return None

    def work(self, frame: Any) -> int:
        """Environment samples a pixel of a drawing pass takes at most (its frame is
        drawn in bands of rows, so that no submission outlasts `vkenv.budget.SUBMIT_WORK`)."""
        return 1

    def __repr__(self) -> str:
        return f"<pass {self.name}>"


def order(passes: Sequence[Pass], prepared: Prepared) -> list[Pass]:
    """``passes`` ordered so each comes after every other that writes what it reads (a
    pass that reads what it writes itself, as the skybox reads depth, is not held back
    by that); among those free to go, the given order. A resource nobody names is a bug,
    and so is a cycle."""
    reads = {p.name: set(p.reads(prepared)) for p in passes}
    writes = {p.name: set(p.writes(prepared)) for p in passes}
    for p in passes:
        unknown = (reads[p.name] | writes[p.name]) - set(RESOURCES)
        if unknown:
            raise ValueError(f"pass {p.name!r} names unknown resources {sorted(unknown)}")
    after = {
        p.name: {q.name for q in passes if q is not p and writes[q.name] & reads[p.name]}
        for p in passes
    }
    done: list[Pass] = []
    left = list(passes)
    while left:
        ready = next((p for p in left if after[p.name] <= {d.name for d in done}), None)
        if ready is None:
            raise ValueError(f"the passes {[p.name for p in left]} wait on each other")
        done.append(ready)
        left.remove(ready)
    return done
